#!/usr/bin/env bash
# Where the DEM kernel's instructions go, per step phase, for the paper's drum (800 particles,
# 55 rpm): valgrind's callgrind counts the instructions of each function, which unlike a clock
# does not depend on the machine's load. Settles the bed, develops the flow for DEVELOP_S (1.0 s)
# of rotation, then profiles PROFILE_S (0.05 s = 5,000 steps, about 1 min under callgrind) on
# THREADS threads (1; on more, callgrind counts each thread's work apart, barrier spinning
# included, so compare the phases, not the totals) and prints the instructions per particle-step.
#
#   bench/profile_drum_kernel.sh [BUILD_DIR]      (default: build)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/lib.sh"
build="${1:-$here/../build}"
bench="$build/solver_drum_bench"
[[ -x "$bench" ]] || { echo "error: $bench not found (build the solver_drum_bench target)" >&2; exit 2; }
command -v valgrind > /dev/null || { echo "error: valgrind not found (Debian package valgrind)" >&2; exit 2; }
threads="${THREADS:-1}"
develop_s="${DEVELOP_S:-1.0}"
profile_s="${PROFILE_S:-0.05}"
work="${WORK:-$(mktemp -d /tmp/drumlab-profile.XXXXXX)}"
bench_load "before the start (instruction counts do not depend on it; the rate under valgrind is no result)"
mkdir -p "$work"
[[ -f "$work/settled.h5" ]] || "$bench" --threads 1 --time 0.001 --warmup 0 --settled "$work/settled.h5" > /dev/null 2>&1
[[ -f "$work/developed.h5" ]] ||
  "$bench" --threads 1 --settled "$work/settled.h5" --warmup "$develop_s" --time 0.001 --save "$work/developed.h5" > /dev/null 2>&1
valgrind --tool=callgrind --separate-threads=yes --callgrind-out-file="$work/callgrind.out" \
  "$bench" --threads "$threads" --time "$profile_s" --warmup 0 --settled "$work/developed.h5" > "$work/run.log" 2>&1
grep '^drumlab' "$work/run.log"
steps=$(bench_steps "$profile_s")
for f in "$work"/callgrind.out*; do
  [[ -s "$f" ]] || continue
  echo "== $(basename "$f"): instructions per particle-step (800 particles, $steps steps), inclusive"
  callgrind_annotate --inclusive=yes "$f" 2>/dev/null |
    grep -E "DemEngine::(Step\(long\) \[clone|Impl::(PairForces|WallsKickChecks|FindWallHits|BuildNeighbours|FindPairs))" |
    sed -E 's/drumlab::solver::contact::ContactModel<[^>]*>/Model/g; s/drumlab::solver:://g; s/(\?\?\?:[^(]*)\(.*$/\1/' |
    awk -v d=$((steps * 800)) '{gsub(",", "", $1); printf "%8.1f  %s\n", $1 / d, $0}' | cut -c1-120
done
echo "(Step's own instructions are the kick + drift and the step's bookkeeping; files in $work)"
