#!/usr/bin/env bash
# Runs two builds of solver_drum_bench on the same cases and compares their final states bit for
# bit (positions, velocities, angular velocities, absorbed heat, energy ledger, as hex floats):
# the check that a refactoring or an optimisation left the results unchanged.
#
#   bench/compare_drum_states.sh OLD_BENCH NEW_BENCH [TIME_S]     (default 0.1 s per case)
# Cases: fill + settle + rotation from scratch (2 threads; one size and a spread of sizes), then from one settled bed: the
# default contact law on 2 and 1 threads, every other sub-model choice, no rolling resistance,
# and the STL drum. Prints one line per case and exits 1 when any differs.
set -euo pipefail
old="$1"
new="$2"
time_s="${3:-0.1}"
work="$(mktemp -d /tmp/drumlab-compare.XXXXXX)"
trap 'rm -rf "$work"' EXIT
"$old" --threads 2 --time 0.01 --warmup 0 --settled "$work/settled.h5" > /dev/null
cases=(
  "scratch|--threads 2 --particles 300 --time $time_s --warmup 0"
  "polydisperse_scratch|--threads 2 --particles 300 --time $time_s --warmup 0 --set particles.size_distribution=\"uniform\" --set particles.diameter_spread_m=0.0005"
  "default_2t|--threads 2 --settled $work/settled.h5 --time $time_s --warmup 0"
  "default_1t|--threads 1 --settled $work/settled.h5 --time $time_s --warmup 0"
  "variants_2t|--threads 2 --settled $work/settled.h5 --time $time_s --warmup 0 --set contact.damping=\"tsuji\" --set contact.friction=\"velocity_decay\" --set contact.rolling_lever_arm=\"effective_radius\" --set contact.wall_rotation_in_rolling=false"
  "no_rolling_2t|--threads 2 --settled $work/settled.h5 --time $time_s --warmup 0 --set contact.rolling=\"none\""
  "stl_2t|--threads 2 --settled $work/settled.h5 --time $time_s --warmup 0 --geometry stl"
)
status=0
for c in "${cases[@]}"; do
  name="${c%%|*}"
  args="${c#*|}"
  eval "\"$old\" $args --dump \"$work/$name.old\"" > "$work/$name.old.out"
  eval "\"$new\" $args --dump \"$work/$name.new\"" > "$work/$name.new.out"
  if cmp -s "$work/$name.old" "$work/$name.new"; then
    echo "$name: identical ($(wc -l < "$work/$name.new") lines, $(tail -1 "$work/$name.new"))"
  else
    status=1
    python3 - "$work/$name.old" "$work/$name.new" "$name" <<'PY'
import sys
a = [l.split() for l in open(sys.argv[1])]
b = [l.split() for l in open(sys.argv[2])]
worst = [0.0] * 10
for la, lb in zip(a, b):
    if la[0] in ("ledger", "steps"):
        continue
    for k in range(10):
        worst[k] = max(worst[k], abs(float.fromhex(la[k + 1]) - float.fromhex(lb[k + 1])))
la = [x for x in a if x[0] == "ledger"][0]
lb = [x for x in b if x[0] == "ledger"][0]
led = [abs(float.fromhex(p) - float.fromhex(q)) / max(abs(float.fromhex(p)), 1e-300) for p, q in zip(la[1:], lb[1:])]
print(f"{sys.argv[3]}: DIFFERENT: max |dx| {max(worst[0:3]):.3g} m, |dv| {max(worst[3:6]):.3g} m/s, "
      f"|dw| {max(worst[6:9]):.3g} rad/s, |dq| {worst[9]:.3g} J; ledger relative {max(led):.3g}")
PY
  fi
done
exit $status
