#!/usr/bin/env bash
# The drum bed side by side with LIGGGHTS 3.8: the paper's drum (800 steel spheres, D = 250 mm,
# depth 12.7 mm) with the contact parameters matched to bench/liggghts/in.drum (one Coulomb
# coefficient 0.5 for both pairs, CDT rolling 0.03 with the effective radius as lever arm and the
# wall's spin left out, e = 0.6 with Tsuji damping), filled by drumlab's own default fill
# (particles.fill = "random") and by LIGGGHTS insert/pack. Each code settles the bed, spins the
# drum for SPIN_S and measures over the next MEASURE_S: the bed's centre-of-mass angle from the
# downward vertical, the drive power M g |x_com| omega, and (drumlab only: LIGGGHTS keeps no
# ledger) the drive power of the energy ledger and the dissipated power.
#
#   bench/run_peer_bed.sh [BUILD_DIR]          (default: build)
# Environment: RPMS (default "15 35 55"), SPIN_S (2.4), MEASURE_S (1.0), LIGGGHTS_SETTLE_S (0.6),
# RANKS (LIGGGHTS MPI ranks, default 1), THREADS (drumlab threads, default 2), SEED (drumlab
# particles.seed, default the config's), SKIP_LIGGGHTS=1 (drumlab only).
# Installs the Debian package liggghts when it is missing (needs root or sudo).
# The wall times hold only on an idle machine (bench/lib.sh): the load average is printed before
# the start and before each run; with a 1-minute load above 0.5 before the start the table gives
# no wall times unless DRUMLAB_BENCH_ALLOW_LOAD=1.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$here/.."
source "$here/lib.sh"
build="${1:-$root/build}"
rpms="${RPMS:-15 35 55}"
spin_s="${SPIN_S:-2.4}"
measure_s="${MEASURE_S:-1.0}"
settle_s="${LIGGGHTS_SETTLE_S:-0.6}"
ranks="${RANKS:-1}"
threads="${THREADS:-2}"
for exe in drumlab solver_drum_bench; do
  [[ -x "$build/$exe" ]] || { echo "error: $build/$exe not found (build the project first)" >&2; exit 2; }
done
# Debian's python3 has python3-h5py and python3-numpy (scripts/install-deps); a pyenv shim may not.
py=/usr/bin/python3
[[ -x "$py" ]] || py=python3
"$py" -c "import h5py, numpy" 2> /dev/null || { echo "error: needs python3-h5py and python3-numpy" >&2; exit 2; }
if [[ "${SKIP_LIGGGHTS:-0}" != 1 ]] && ! command -v liggghts > /dev/null; then
  echo "== installing the Debian package liggghts"
  SUDO=""
  [[ "$(id -u)" -eq 0 ]] || SUDO="sudo"
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends liggghts
fi
work="$(mktemp -d /tmp/drumlab-peer-bed.XXXXXX)"
trap 'rm -rf "$work"' EXIT
"$build/solver_drum_bench" --write-stl "$work/stl" > /dev/null
bench_start

# Numbers from the environment reach Python as arguments, never as code.
since() { "$py" -c 'import sys, time; print(f"{time.time() - float(sys.argv[1]):.1f}")' "$1"; }
results="$work/results.txt"
: > "$results"
for rpm in $rpms; do
  # drumlab: the paper's config with the matched contact law, no thermal model, snapshots every
  # 0.01 s so the centre of mass is taken from positions exactly as for LIGGGHTS.
  out="$work/drumlab_$rpm"
  sets=(drum.rpm="$rpm" thermal.enabled=false run.threads="$threads" run.duration_s="$("$py" -c 'import sys; print(float(sys.argv[1]) + float(sys.argv[2]))' "$spin_s" "$measure_s")"
        contact.damping=tsuji contact.rolling_lever_arm=effective_radius contact.wall_rotation_in_rolling=false
        contact.particle_particle.static_friction=0.5 contact.particle_particle.dynamic_friction=0.5
        contact.particle_wall.static_friction=0.5 contact.particle_wall.dynamic_friction=0.5
        output.snapshot_interval_s=0.01 output.timeseries_interval_s=0.01)
  [[ -n "${SEED:-}" ]] && sets+=(particles.seed="$SEED")
  args=()
  for s in "${sets[@]}"; do args+=(--set "$s"); done
  echo "== drumlab $rpm rpm"
  bench_load "before drumlab at $rpm rpm"
  start=$(date +%s.%N)
  "$build/drumlab" simulate "$root/data/paper/drum.toml" --out "$out" "${args[@]}" > "$out.log" 2>&1 ||
    { echo "drumlab failed, see the tail:" >&2; tail -5 "$out.log" >&2; exit 1; }
  echo "drumlab_wall_s $rpm $(since "$start")" >> "$results"
  "$py" - "$out" "$rpm" "$spin_s" "$measure_s" >> "$results" <<'PY'
import csv, math, sys
import h5py, numpy as np
out, rpm, spin, meas = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
omega = rpm * 2 * math.pi / 60
f = h5py.File(out + "/snapshots.h5", "r")
t = f["particles/all/position/time"][:]
x = f["particles/all/position/value"]
r = f["particles/all/radius"][:]
m = 7750.0 * 4.0 / 3.0 * math.pi * r ** 3
sel = [k for k in range(len(t)) if t[k] >= spin - 1e-9 and t[k] <= spin + meas + 1e-9]
com = np.array([(m[:, None] * x[k]).sum(0) / m.sum() for k in sel])
ang = np.degrees(np.arctan2(np.abs(com[:, 0]), -com[:, 1]))
power = m.sum() * 9.81 * np.abs(com[:, 0]) * omega
rows = list(csv.DictReader(open(out + "/timeseries.csv")))
def at(tt):
    return min(rows, key=lambda row: abs(float(row["time_s"]) - tt))
a, b = at(spin), at(spin + meas)
dt = float(b["time_s"]) - float(a["time_s"])
work = (float(b["input_work_J"]) - float(a["input_work_J"])) / dt
diss = sum(float(b[k]) - float(a[k]) for k in b if k.startswith("dissipated_")) / dt
print(f"drumlab {rpm:g} {ang.mean():.2f} {power.mean():.4f} {work:.4f} {diss:.4f}")
PY
  if [[ "${SKIP_LIGGGHTS:-0}" != 1 ]]; then
    echo "== LIGGGHTS $rpm rpm ($ranks rank(s))"
    bench_load "before LIGGGHTS at $rpm rpm"
    launcher=()
    [[ $ranks -gt 1 ]] && launcher=(mpirun --allow-run-as-root --oversubscribe --mca mpi_yield_when_idle 1 -np "$ranks")
    lig="$work/liggghts_$rpm"
    mkdir -p "$lig"
    start=$(date +%s.%N)
    (cd "$lig" && "${launcher[@]}" liggghts -in "$here/liggghts/in.drum" -var stldir "$work/stl" \
        -var settle_steps "$(bench_steps "$settle_s")" -var warm_steps "$(bench_steps "$spin_s")" \
        -var run_steps "$(bench_steps "$measure_s")" -var rpm "$rpm" -var dump_every 1000 -var dump_file "$lig/bed.dump" \
        -log "$lig/log" > "$lig/out" 2>&1) || { echo "LIGGGHTS failed, see the tail:" >&2; tail -5 "$lig/out" >&2; exit 1; }
    echo "liggghts_wall_s $rpm $(since "$start")" >> "$results"
    "$py" - "$lig/bed.dump" "$rpm" >> "$results" <<'PY'
import math, sys
import numpy as np
path, rpm = sys.argv[1], float(sys.argv[2])
omega = rpm * 2 * math.pi / 60
lines = open(path).read().split("ITEM: TIMESTEP")[1:]
angles, powers = [], []
for block in lines:
    rows = block.split("ITEM: ATOMS")[1].strip().split("\n")[1:]
    a = np.array([[float(v) for v in row.split()] for row in rows])
    m, x, y = a[:, 1], a[:, 2], a[:, 3]
    cx, cy = (m * x).sum() / m.sum(), (m * y).sum() / m.sum()
    angles.append(math.degrees(math.atan2(abs(cx), -cy)))
    powers.append(m.sum() * 9.81 * abs(cx) * omega)
print(f"liggghts {rpm:g} {np.mean(angles):.2f} {np.mean(powers):.4f}")
PY
  fi
done

allowed=1
verdict="$(bench_ratio_allowed)" || allowed=0
"$py" - "$results" "$allowed" "$verdict" <<'PY'
import sys
d, l, wall = {}, {}, {}
allowed, verdict = sys.argv[2] == "1", sys.argv[3]
for line in open(sys.argv[1]):
    p = line.split()
    if p[0] == "drumlab": d[p[1]] = [float(v) for v in p[2:]]
    elif p[0] == "liggghts": l[p[1]] = [float(v) for v in p[2:]]
    elif allowed: wall[(p[0], p[1])] = p[2]
print()
print("| rpm | drumlab COM angle | LIGGGHTS COM angle | diff | drumlab drive power M g|x|w | LIGGGHTS | diff | drumlab ledger drive power | drumlab dissipated power | wall s drumlab / LIGGGHTS |")
print("|---|---|---|---|---|---|---|---|---|---|")
ok = True
for rpm in d:
    a, p, w, q = d[rpm]
    if rpm in l:
        la, lp = l[rpm]
        da, dp = a - la, (p - lp) / lp
        ok = ok and abs(da) <= 3.0 and abs(dp) <= 0.10
        print(f"| {rpm} | {a:.1f} deg | {la:.1f} deg | {da:+.1f} deg | {p:.3f} W | {lp:.3f} W | {100*dp:+.1f} % | {w:.3f} W | {q:.3f} W | "
              f"{wall.get(('drumlab_wall_s', rpm), '-')} / {wall.get(('liggghts_wall_s', rpm), '-')} |")
    else:
        print(f"| {rpm} | {a:.1f} deg | - | - | {p:.3f} W | - | - | {w:.3f} W | {q:.3f} W | {wall.get(('drumlab_wall_s', rpm), '-')} / - |")
if l:
    print("floor (COM angle within 3 deg, drive power within 10 %):", "met" if ok else "NOT met")
if verdict:
    print(verdict)
PY
