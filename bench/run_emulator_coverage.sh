#!/usr/bin/env bash
# Coverage of the calibration on the emulator (issue 25 item 6), on the embedded drum: for each
# seed a synthetic experiment of data/embedded/truth.toml with its own truth bed (particles.seed),
# its own repeat spread and noise (synth.seed), one packing per condition, and convection off, so
# that λ has a truth to cover as the mechanics do; each is fitted by `drumlab calibrate` with the
# design shipped in data/embedded/mechanics (read, never written): a seed runs its five truth
# windows and the confirmation windows at its fit, no design window. Prints each seed's fit ± σ,
# z = (fit − truth) / σ, and the share of parameters within 2σ.
#   bench/run_emulator_coverage.sh [OUT]      SEEDS="1 2 3 4 5" by default; needs build/drumlab
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/emulator-coverage}
seeds=${SEEDS:-"1 2 3 4 5"}
drumlab=${DRUMLAB:-build/drumlab}
mkdir -p "$out"
source bench/lib.sh
bench_start
for s in $seeds; do
  d="$out/seed-$s"
  rm -rf "$d"
  t0=$(date +%s)
  "$drumlab" synth experiment data/embedded/truth.toml --out "$d/data" --store "$d/truth-store" \
    --set synth.seed=$((100 + s)) --set particles.seed=$((20221121 + 1000 * s)) --set particles.packings=1 \
    --set effects.convection.enabled=false > "$d.synth.log" 2>&1
  t1=$(date +%s)
  "$drumlab" calibrate "$d/data/job.toml" --out "$d/calibration" --store "$d/store" \
    --read-store data/embedded/mechanics > "$d.calibrate.log" 2>&1
  t2=$(date +%s)
  windows=$(find "$d/store" -name 'mechanics_*.h5' 2>/dev/null | wc -l)
  echo "seed $s: experiment $((t1 - t0)) s, calibration $((t2 - t1)) s, DEM windows run by the fit: $windows"
done
python3 - "$out" $seeds <<'PY'
import json, sys, pathlib
out, seeds = pathlib.Path(sys.argv[1]), sys.argv[2:]
# The truth of data/embedded/truth.toml; every lambda (one per condition, or a shared one) is 0.45.
truth = {"dynamic_friction": 0.40, "restitution": 0.70, "rolling_friction": 0.05}
# value: the posterior's mean; std: the posterior's; std_scaled: the same scaled by sqrt(chi2 / dof)
# where that exceeds 1; interval: the posterior's central 95 % (emulator.json quantiles 2.5, 97.5).
inside = {"std": 0, "std_scaled": 0, "interval": 0}
total = 0
for s in seeds:
    cal = out / f"seed-{s}" / "calibration"
    j = json.loads((cal / "summary.json").read_text())
    post = json.loads((cal / "emulator.json").read_text())["posterior"]
    row = []
    for name, u in j["uncertainty"].items():
        t = truth.get(name, 0.45 if name.startswith("lambda") else None)
        for kind in ("std", "std_scaled"):
            inside[kind] += abs(u["value"] - t) <= 2.0 * u[kind]
        q = post["quantiles"][post["names"].index(name)]
        inside["interval"] += q[0] <= t <= q[-1]
        total += 1
        row.append(f"{name} {u['value']:.4g} ± {u['std']:.2g} (z {(u['value'] - t) / u['std']:+.2f})")
    print(f"seed {s}: " + ", ".join(row))
for kind, n in inside.items():
    what = "in the 95 % interval" if kind == "interval" else f"within 2 {kind}"
    print(f"{what}: {n} of {total} ({100.0 * n / total:.0f} %)")
PY
