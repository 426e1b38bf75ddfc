#!/usr/bin/env bash
# The DEM kernel against LIGGGHTS 3.8 (issue 26), both codes in this one script, alternating:
# for each drum size and each of RUNS runs, drumlab on 1 and 2 threads and LIGGGHTS on 1 and 2
# MPI ranks, then per run the ratio of the faster drumlab to the faster LIGGGHTS configuration.
#
#   bench/run_kernel_bench.sh [--force] [BUILD_DIR]          (default: build)
# Environment: SIZES (default "800 8000"; 80000 is the largest drum: its settle takes 35 minutes
# on 2 threads, once with SETTLED_DIR, and a run of the default window hours, so give it
# WARM_S=0.05 RUN_S=0.05 TIMED_MAX_OVERLAP=0.95, about 15 minutes a run), SHAPE
# (wide: the scaled diameter below, the default; deep: the paper's diameter and rpm, a drum
# 12.7 mm x N / 800 deep, as issue 26's 8,000-particle case, ten grains deep),
# RUNS (3), WARM_S (0.2 s of rotation from the settled bed, untimed) and RUN_S (0.5 s timed): the
# same window of drum time in both codes, from the same settled bed (drumlab settles it once and
# writes it for LIGGGHTS, bench/liggghts/in.drum's from_data), and SETTLED_DIR (a folder that
# keeps the settled beds between invocations, e.g. for the 80,000-particle drum, whose settle
# takes longer than its timed runs; default: a fresh one).
#
# Timings hold only on an idle machine (bench/lib.sh): the load average is printed before the
# start and before each run, and with a 1-minute load above 0.5 before the start the script
# reports no ratio (only the raw rates, marked) unless --force or DRUMLAB_BENCH_ALLOW_LOAD=1 is
# given. Nothing else of ours may run beside it.
#
# The scaled drums (issue 26 item 3) keep the physics of the paper's drum: the same particles,
# contact law, time step, fill fraction (N grows with D^2: D = 0.25 m x sqrt(N / 800)) and the
# two-grain depth (12.7 mm), and the same Froude number omega^2 R / g (rpm = 55 x sqrt(0.25 m /
# D)), so the bed flows in the same regime: 800 -> 0.25 m at 55 rpm, 8,000 -> 0.7906 m at 30.93
# rpm, 80,000 -> 2.5 m at 17.39 rpm. LIGGGHTS runs the same drum (bench/liggghts/in.drum with
# drum_radius, count and the STL meshes written by solver_drum_bench --write-stl for that drum).
# LIGGGHTS runs in its fastest setting found on this machine (bench/README.md): the coarsest
# meshes that keep the geometry (end discs of 20-63 sectors in two bands, ring facets with the
# chord error of 360 on the paper's drum), the MPI grid split along x (processors * * 1), a
# neighbour skin of LIGGGHTS_SKIN (1.6 mm: 10 % faster than drumlab's 0.8 mm in LIGGGHTS, while
# drumlab's rate is flat from 0.8 to 1.6 mm), and the faster of 1 and 2 ranks. LIGGGHTS_MESH=RING,SECTORS,BAND_M overrides the mesh (e.g.
# 360,120,0.0125, the finer discs used before 2026-12-24, 3x slower in LIGGGHTS).
set -euo pipefail
if [[ "${1:-}" == "--force" ]]; then
  export DRUMLAB_BENCH_ALLOW_LOAD=1
  shift
fi
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/lib.sh"
build="${1:-$here/../build}"
bench="$build/solver_drum_bench"
[[ -x "$bench" ]] || { echo "error: $bench not found (build the solver_drum_bench target)" >&2; exit 2; }
command -v liggghts > /dev/null || { echo "error: liggghts not found (Debian package liggghts)" >&2; exit 2; }
sizes="${SIZES:-800 8000}"
runs="${RUNS:-3}"
run_s="${RUN_S:-0.5}"
warm_s="${WARM_S:-0.2}"
# Both codes time the same window of drum time: WARM_S of rotation from the same settled bed, then
# RUN_S.
lig_warm_steps=$(bench_steps "$warm_s")
lig_run_steps=$(bench_steps "$run_s")
work="$(mktemp -d /tmp/drumlab-kernel.XXXXXX)"
trap 'rm -rf "$work"' EXIT
settled_dir="${SETTLED_DIR:-$work}"
mkdir -p "$settled_dir"
bench_start
rate_of() { sed -n 's/.*particle_steps_per_s=\([0-9.e+-]*\).*/\1/p' | tail -1; }

shape="${SHAPE:-wide}"
drum() {  # N -> "diameter_m depth_m rpm" (N and SHAPE reach Python as arguments)
  python3 -c '
import math, sys
n, shape = int(sys.argv[1]), sys.argv[2]
if shape == "deep":
    d, depth, rpm = 0.25, 0.0127 * n / 800, 55.0
else:
    d = 0.25 * math.sqrt(n / 800)
    depth, rpm = 0.0127, 55 * math.sqrt(0.25 / d)
print(f"{d:.6g} {depth:.6g} {rpm:.6g}")' "$1" "$shape"
}

results="$work/results.txt"
: > "$results"
for n in $sizes; do
  read -r diameter depth rpm <<< "$(drum "$n")"
  radius=$(python3 -c 'import sys; print(float(sys.argv[1]) / 2)' "$diameter")
  sets=(--particles "$n" --rpm "$rpm" --set "drum.inner_diameter_m=$diameter" --set "drum.depth_m=$depth")
  echo "== $n particles ($shape): drum ${diameter} m x ${depth} m, $rpm rpm"
  # drumlab settles the bed once (untimed, on 2 threads) and writes it for LIGGGHTS: both codes
  # start every run from it. The fill drops particles from up to a drum diameter: from 0.79 m a
  # sphere lands at 3.9 m/s, and on the 2 MPa ring Hertz gives an impact overlap of
  # (15 m v^2 / (16 E* sqrt(R)))^(2/5) = 56 % of its radius, above the default blow-up limit of
  # 15 %; from 2.5 m (80,000 particles) at 7 m/s, 90 % (a settle stopped there, 2026-12-25). The
  # settle alone allows 300 %. The timed runs take 50 %: in the rotating wide drum of 8,000
  # particles the hardest impacts of 0.7 s reach 14-16 % of the radius (0.139 and 0.158 in two runs,
  # 2026-12-25), and a run that stops at the check times nothing (the check costs the same at any
  # limit; LIGGGHTS checks none). TIMED_MAX_OVERLAP overrides the 50 %: the settled bed of 80,000
  # particles rests with 69 % on the soft ring at its deepest point (0.9 m of bed). A bed in
  # SETTLED_DIR is reused only when the options it was settled with (kept beside it) are this
  # drum's.
  settled="$settled_dir/settled_${shape}_$n.h5"
  key="${sets[*]}"
  if [[ -f "$settled" && "$(cat "$settled.key" 2> /dev/null)" != "$key" ]]; then
    echo "$settled: settled for other options, settling again"
    rm -f "$settled" "$settled.key"
  fi
  "$bench" "${sets[@]}" --threads 2 --max-overlap 3 --settled "$settled" --write-liggghts-data "$work/bed_$n.data" > "$work/settle_$n.log" 2>&1 ||
    { echo "drumlab failed:" >&2; tail -5 "$work/settle_$n.log" >&2; exit 1; }
  [[ -f "$settled.key" ]] || echo "$key" > "$settled.key"
  mesh=()
  [[ -n "${LIGGGHTS_MESH:-}" ]] && mesh=(--stl-mesh "$LIGGGHTS_MESH")
  "$bench" "${sets[@]}" --write-stl "$work/stl_$n" "${mesh[@]}"
  for run in $(seq 1 "$runs"); do
    echo "-- run $run"
    bench_load "before run $run"
    bench_cores "$build"
    for threads in 1 2; do
      out="$("$bench" "${sets[@]}" --threads "$threads" --time "$run_s" --warmup "$warm_s" --max-overlap "${TIMED_MAX_OVERLAP:-0.5}" \
        --settled "$settled" 2>&1)" || { echo "drumlab failed (n=$n, $threads threads):" >&2; echo "$out" | tail -3 >&2; exit 1; }
      r=$(echo "$out" | grep '^drumlab' | rate_of)
      used=$(echo "$out" | sed -n 's/.*DEM engine: \(.*\)/\1/p' | tail -1)
      used_threads=$(echo "$used" | grep -o '^[0-9]*')
      echo "drumlab  n=$n threads=$threads rate=$r (engine: $used)"
      echo "$n $run drumlab $threads $r ${used_threads:-$threads}" >> "$results"
    done
    for ranks in 1 2; do
      launcher=()
      [[ $ranks -gt 1 ]] && launcher=(mpirun --allow-run-as-root --oversubscribe -np "$ranks")
      log="$work/lig_${n}_${run}_$ranks.log"
      (cd "$work" && timeout 7200 "${launcher[@]}" liggghts -in "$here/liggghts/in.drum" -var stldir "$work/stl_$n" \
          -var from_data 1 -var data_file "$work/bed_$n.data" -var warm_steps "$lig_warm_steps" -var run_steps "$lig_run_steps" -var rpm "$rpm" \
          -var drum_radius "$radius" -var drum_depth "$depth" -var count "$n" -var skin "${LIGGGHTS_SKIN:-0.0016}" \
          -log "$log" > "$log.out" 2>&1) ||
        { echo "LIGGGHTS failed, see $log.out:" >&2; tail -5 "$log.out" >&2; exit 1; }
      r=$(python3 - "$log" <<'PY'
import re, sys
m = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", open(sys.argv[1]).read())
t, p, n, a = m[-1]
print(f"{int(n) * int(a) / float(t):.4g}")
PY
)
      echo "LIGGGHTS n=$n ranks=$ranks rate=$r"
      echo "$n $run liggghts $ranks $r $ranks" >> "$results"
    done
  done
done
bench_load "after the last run"
allowed=1
verdict="$(bench_ratio_allowed)" || allowed=0

echo
python3 - "$results" "$allowed" "$verdict" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
allowed, verdict = sys.argv[2] == "1", sys.argv[3]
rate = {(int(n), int(run), code, int(k)): float(r) for n, run, code, k, r, _ in rows}
used = {(int(n), int(run), code, int(k)): int(u) for n, run, code, k, _, u in rows}
sizes = sorted({k[0] for k in rate})
runs = sorted({k[1] for k in rate})
print(f"{'particles':>9} {'code':<22} " + " ".join(f"{'run ' + str(r):>10}" for r in runs) + f" {'per core':>10}")
print(f"{'':>9} {'':<22} particle-steps/s; per core: the median over the runs / threads (or ranks) used")
for n in sizes:
    for code, k, unit in (("drumlab", 1, "thread"), ("drumlab", 2, "threads"), ("liggghts", 1, "rank"), ("liggghts", 2, "ranks")):
        v = [rate[(n, r, code, k)] for r in runs]
        cores = used[(n, runs[0], code, k)]
        print(f"{n:>9} {code + ' ' + str(k) + ' ' + unit:<22} " + " ".join(f"{x:>10.4g}" for x in v) +
              f" {statistics.median(v) / cores:>10.4g}")
    if not allowed:
        continue  # the thread scaling is a ratio too
    if all(used[(n, r, 'drumlab', 2)] == 2 for r in runs):
        eff = [rate[(n, r, 'drumlab', 2)] / (2 * rate[(n, r, 'drumlab', 1)]) for r in runs]
        print(f"{n:>9} drumlab parallel efficiency on 2 threads: " + " ".join(f"{100 * e:.0f} %" for e in eff))
    else:
        slower = [rate[(n, r, 'drumlab', 2)] / rate[(n, r, 'drumlab', 1)] for r in runs]
        print(f"{n:>9} drumlab: 2 requested, the engine chose 1 thread (too small to pay); 2/1 rate " +
              " ".join(f"{x:.3f}" for x in slower))
print()
if verdict:
    print(verdict)
if not allowed:
    sys.exit(0)
for n in sizes:
    ratios = []
    for r in runs:
        ours = max(rate[(n, r, 'drumlab', 1)], rate[(n, r, 'drumlab', 2)])
        theirs = max(rate[(n, r, 'liggghts', 1)], rate[(n, r, 'liggghts', 2)])
        ratios.append(ours / theirs)
    print(f"{n} particles: drumlab (faster of 1 and 2 threads) / LIGGGHTS (faster of 1 and 2 ranks), per run: " +
          ", ".join(f"{x:.2f}" for x in ratios) + f"; floor 3, goal 5: {'met' if min(ratios) >= 3 else 'NOT met'}")
PY
