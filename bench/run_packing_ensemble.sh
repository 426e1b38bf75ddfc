#!/usr/bin/env bash
# Packing ensembles of the paper's drum (particles.packings):
#  1. cost: one drum on one thread, one drum on THREADS threads and an ensemble of 4 on THREADS
#     threads (55 rpm, 4 s of rotation, mechanics only), one after the other in this run; prints
#     the wall times and the ensemble's over the one-thread drum's (issue 26's floor: 2.2).
#  2. spread: PACKINGS packings (default 8) at 15 and 55 rpm, each settled, rotated
#     WINDOW_START_S and recorded over WINDOW_LENGTH_S (default 2 s + 2 s, the embedded data's
#     window); prints per packing and as mean +- std the centre-of-mass angle, the dynamic angle
#     of repose, the dissipated power (heat generated at lambda = 1 over the window), the regime.
#
#   bench/run_packing_ensemble.sh [BUILD_DIR]      (default: build)
# Environment: THREADS (2), PACKINGS (8), RPMS ("15 55"), WINDOW_START_S (2), WINDOW_LENGTH_S (2),
# SKIP_COST=1, SKIP_SPREAD=1.
# Timings hold only on an idle machine (bench/lib.sh): the load average is printed before the
# start and before each timed run; with a 1-minute load above 0.5 before the start the cost ratio
# is not reported unless DRUMLAB_BENCH_ALLOW_LOAD=1.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$here/.."
source "$here/lib.sh"
build="${1:-$root/build}"
threads="${THREADS:-2}"
packings="${PACKINGS:-8}"
rpms="${RPMS:-15 55}"
start_s="${WINDOW_START_S:-2}"
length_s="${WINDOW_LENGTH_S:-2}"
drumlab="$build/drumlab"
[[ -x "$drumlab" ]] || { echo "error: $drumlab not found (build the project first)" >&2; exit 2; }
py=/usr/bin/python3
[[ -x "$py" ]] || py=python3
work="$(mktemp -d /tmp/drumlab-ensemble.XXXXXX)"
trap 'rm -rf "$work"' EXIT
config="$root/data/paper/drum.toml"
bench_start

timed() {  # out_dir, then simulate arguments; prints the wall seconds
  local out=$1
  shift
  local t0
  t0=$(date +%s.%N)
  "$drumlab" simulate "$config" --out "$out" "$@" > "$out.log" 2>&1 ||
    { echo "drumlab failed, see the tail:" >&2; tail -5 "$out.log" >&2; exit 1; }
  "$py" -c 'import sys, time; print(f"{time.time() - float(sys.argv[1]):.1f}")' "$t0"
}

if [[ "${SKIP_COST:-0}" != 1 ]]; then
  echo "== cost: 55 rpm, 4 s of rotation, mechanics only, $threads threads"
  common=(--set drum.rpm=55 --set thermal.enabled=false --set run.duration_s=4)
  bench_load "before one drum on 1 thread"
  one=$(timed "$work/one" "${common[@]}" --set run.threads=1 --set particles.packings=1)
  bench_load "before one drum on $threads threads"
  both=$(timed "$work/both" "${common[@]}" --set run.threads="$threads" --set particles.packings=1)
  bench_load "before the ensemble of 4"
  four=$(timed "$work/four" "${common[@]}" --set run.threads="$threads" --set particles.packings=4)
  echo "one drum $one s on 1 thread, $both s on $threads threads; ensemble of 4 $four s on $threads threads"
  if bench_ratio_allowed; then
    "$py" -c 'import sys; one, four = map(float, sys.argv[1:]); print(f"ratio {four / one:.3f} over the drum on one thread (floor of issue 26: at most 2.2; drums below 3,000 particles run side by side in the ensemble, one per thread)")' "$one" "$four"
  fi
fi

if [[ "${SKIP_SPREAD:-0}" != 1 ]]; then
  for rpm in $rpms; do
    echo "== spread: $packings packings at $rpm rpm (window ${start_s} s + ${length_s} s)"
    bench_load "before $rpm rpm"
    out="$work/spread_$rpm"
    wall=$(timed "$out" --set drum.rpm="$rpm" --set particles.packings="$packings" --set run.threads="$threads" \
      --set thermal.window_start_s="$start_s" --set thermal.window_length_s="$length_s" --set run.duration_s=60)
    "$py" - "$out/summary.json" "$rpm" "$wall" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
e = j["ensemble"]
names = [("centre_of_mass_angle_deg", "COM angle [deg]", 1), ("dynamic_angle_of_repose_deg", "dynamic angle [deg]", 1),
         ("generated_power_W", "dissipated power [W]", 3), ("end_wall_weight_share", "end-wall weight share (at rest)", 3)]
print(f"| seed | regime | " + " | ".join(n[1] for n in names) + " |")
print("|---|---|" + "---|" * len(names))
for k, seed in enumerate(e["seeds"]):
    print(f"| {seed} | {e['regime'][k]} | " + " | ".join(f"{e[n[0]]['values'][k]:.{n[2]}f}" for n in names) + " |")
print(f"| mean +- std | | " + " | ".join(f"{e[n[0]]['mean']:.{n[2]}f} +- {e[n[0]]['std']:.{n[2]}f}" for n in names) + " |")
p = e["generated_power_W"]
print(f"rpm {sys.argv[2]}: relative spread of the dissipated power {p['std'] / p['mean']:.3f}; "
      f"wall {sys.argv[3]} s for {len(e['seeds'])} packings")
PY
  done
fi
