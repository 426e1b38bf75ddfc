#!/usr/bin/env bash
# Runs the paper's drum (800 particles, 55 rpm, dt 1e-5 s, after settling) in drumlab and in
# LIGGGHTS 3.8 side by side, alternating (drumlab, LIGGGHTS, drumlab, ...), and prints both rates
# (particle-steps per second) of each run and their ratio.
#
#   bench/run_drum_bench.sh [BUILD_DIR]        (default: build)
# Environment: THREADS (drumlab threads and LIGGGHTS MPI ranks, default 2), RUNS (alternating
# runs of each code, default 2), RUN_S (timed drum time, default 0.5), LIGGGHTS_RUN_S (LIGGGHTS
# timed drum time after 0.4 s of settling and 0.1 s of rotation, default 0.2),
# LIGGGHTS_ONE_RANK=1 also times LIGGGHTS on one rank in each run.
#
# Timings hold only on an idle machine (bench/lib.sh): the load average is printed before the
# start and before each run; with a 1-minute load above 0.5 before the start no ratio (and no
# projection) is reported unless DRUMLAB_BENCH_ALLOW_LOAD=1.
#
# drumlab's OpenMP threads either spin (the default) or sleep (OMP_WAIT_POLICY=passive) at
# barriers; on a shared, oversubscribed machine spinning is ten times slower, on an idle one it is
# faster. A short probe of both picks the policy of the timed runs (both probe rates are printed).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/lib.sh"
build="${1:-$here/../build}"
threads="${THREADS:-2}"
runs="${RUNS:-2}"
run_s="${RUN_S:-0.5}"
bench="$build/solver_drum_bench"
[[ -x "$bench" ]] || { echo "error: $bench not found (build the solver_drum_bench target)" >&2; exit 2; }
work="$(mktemp -d /tmp/drumlab-bench.XXXXXX)"
trap 'rm -rf "$work"' EXIT
rate_of() { sed -n 's/.*particle_steps_per_s=\([0-9.e+-]*\).*/\1/p' | tail -1; }
bench_start

echo "== drumlab: settle once, 0.2 s warm-up, ${run_s} s timed, $threads threads"
"$bench" --threads "$threads" --time 0.01 --warmup 0 --settled "$work/settled.h5" > /dev/null
# Probe both barrier wait policies briefly, then time the better one.
probe_spin="$("$bench" --threads "$threads" --time 0.02 --warmup 0 --settled "$work/settled.h5" | grep '^drumlab' | rate_of)"
probe_passive="$(OMP_WAIT_POLICY=passive "$bench" --threads "$threads" --time 0.02 --warmup 0 --settled "$work/settled.h5" | grep '^drumlab' | rate_of)"
policy=$(python3 -c 'import sys; print("passive" if float(sys.argv[1]) > float(sys.argv[2]) else "active")' "$probe_passive" "$probe_spin")
echo "probe (0.02 s): spinning $probe_spin, passive $probe_passive particle-steps/s -> OMP_WAIT_POLICY=$policy"
have_liggghts=0
if command -v liggghts > /dev/null; then
  have_liggghts=1
  "$bench" --write-stl "$work/stl"
  run_steps=$(bench_steps "${LIGGGHTS_RUN_S:-0.2}")
  lig() {  # ranks log
    local ranks=$1 log=$2 launcher=()
    if [[ $ranks -gt 1 ]]; then
      launcher=(mpirun --allow-run-as-root --oversubscribe --mca mpi_yield_when_idle 1 -np "$ranks")
    fi
    (cd "$work" && timeout 600 "${launcher[@]}" liggghts -in "$here/liggghts/in.drum" -var stldir "$work/stl" \
        -var settle_steps 40000 -var warm_steps 10000 -var run_steps "$run_steps" -var rpm 55 -log "$log" \
        > "$log.out" 2>&1) || { echo "LIGGGHTS failed, see $log.out:" >&2; tail -5 "$log.out" >&2; return 1; }
    # The last "Loop time of T on P procs for N steps with A atoms" is the timed run.
    python3 - "$log" <<'PY'
import re, sys
m = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", open(sys.argv[1]).read())
t, p, n, a = m[-1]
print(f"{int(n) * int(a) / float(t):.4g} {t} {p} {n} {a}")
PY
  }
  echo "== LIGGGHTS $(liggghts -h 2>/dev/null | grep -o 'LIGGGHTS-PUBLIC [0-9.]*' | head -1): mesh drum, hertz + tangential history + CDT rolling, $threads rank(s)"
else
  echo "== LIGGGHTS not installed (Debian package 'liggghts'): LIGGGHTS is not measured"
fi

ours=()
theirs=()
for run in $(seq 1 "$runs"); do
  bench_load "before run $run"
  line="$(OMP_WAIT_POLICY=$policy "$bench" --threads "$threads" --time "$run_s" --warmup 0.2 --settled "$work/settled.h5" | grep -E '^(drumlab|timing)')"
  echo "$line"
  ours+=("$(echo "$line" | grep '^drumlab' | rate_of)")
  [[ $have_liggghts == 1 ]] || continue
  r=""
  if out=$(lig "$threads" "$work/lig${threads}_$run.log"); then
    read -r r t p n a <<< "$out"
    echo "LIGGGHTS: ranks=$p steps=$n atoms=$a loop_s=$t particle_steps_per_s=$r"
  fi
  theirs+=("$r")
  if [[ "${LIGGGHTS_ONE_RANK:-0}" == 1 && "$threads" != 1 ]]; then
    if out=$(lig 1 "$work/lig1_$run.log"); then
      read -r r1 t p n a <<< "$out"
      echo "LIGGGHTS: ranks=1 steps=$n atoms=$a loop_s=$t particle_steps_per_s=$r1"
    fi
  fi
done

echo
printf '%-5s %-34s %14s\n' "run" "code" "particle-steps/s"
for k in "${!ours[@]}"; do
  printf '%-5s %-34s %14.4g\n' "$((k + 1))" "drumlab ($threads threads, $policy)" "${ours[$k]}"
  if [[ -n "${theirs[$k]:-}" ]]; then
    printf '%-5s %-34s %14.4g\n' "$((k + 1))" "LIGGGHTS 3.8 ($threads MPI ranks)" "${theirs[$k]}"
  fi
done
bench_ratio_allowed || exit 0
for k in "${!ours[@]}"; do
  if [[ -n "${theirs[$k]:-}" ]]; then
    python3 -c "import sys; print(f'run {sys.argv[1]}: ratio drumlab / LIGGGHTS {float(sys.argv[2]) / float(sys.argv[3]):.2f}')" \
      "$((k + 1))" "${ours[$k]}" "${theirs[$k]}"
  else
    echo "run $((k + 1)): ratio not available (LIGGGHTS was not measured)"
  fi
done
python3 -c "import sys; r = min(map(float, sys.argv[1:])); print(f'projected wall time of the full run (1.8e8 steps x 800 particles) at the slowest run: {1.8e8*800/r/3600:.1f} h')" "${ours[@]}"
