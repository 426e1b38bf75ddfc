# Shared by the benchmark scripts that report a speed (source it; issue 26 item 4).
#
# A wall-clock rate taken beside other work measures the scheduler as much as the code (on the
# project's 2-core machine at load 3-11, LIGGGHTS's MPI ranks spin and are descheduled). So a
# script prints the load average before it starts (bench_start), when nothing of ours runs, and
# reports a ratio or a speed-up only when the 1-minute load was then at most BENCH_MAX_LOAD
# (bench_ratio_allowed), unless told to by DRUMLAB_BENCH_ALLOW_LOAD=1. Raw rates are still printed,
# marked as not results. The loads printed before each run (bench_load) are for the reader: they
# include the script's own previous runs, so they decide nothing. Where a peer code is timed, the
# two codes alternate run by run, so a change of load hits both.

BENCH_MAX_LOAD=0.5
bench_idle=1  # 0 when the load before the start was above BENCH_MAX_LOAD

# Steps of the benchmarks' time step (1e-5 s) in SECONDS of drum time; the value reaches Python as
# an argument, never as code.
bench_steps() {  # SECONDS
  python3 -c 'import sys; print(int(round(float(sys.argv[1]) / 1e-5)))' "$1"
}

# The 1-minute load average.
bench_load1() { cut -d' ' -f1 /proc/loadavg; }

# Prints the load average as "load average LABEL: 1 5 15 (1, 5, 15 min); N cores".
bench_load() {  # LABEL
  echo "load average $1: $(cut -d' ' -f1-3 /proc/loadavg) (1, 5, 15 min); $(nproc) cores"
}

# The cache line's round trip between cpus 0 and 1 (bench_core_round_trip in BUILD_DIR, when built):
# two-thread rates depend on it as much as on the load (core_round_trip.cpp).
bench_cores() {  # BUILD_DIR
  [[ -x "$1/bench_core_round_trip" ]] && "$1/bench_core_round_trip" || true
}

# Before the first run: prints the load and records whether the machine is idle.
bench_start() {
  bench_load "before the start"
  awk -v l="$(bench_load1)" -v m="$BENCH_MAX_LOAD" 'BEGIN { exit !(l + 0 <= m + 0) }' || bench_idle=0
  [[ $bench_idle == 1 ]] || echo "the machine is not idle (1-minute load above $BENCH_MAX_LOAD): no ratio will be reported" \
    "unless DRUMLAB_BENCH_ALLOW_LOAD=1"
}

# Succeeds when the ratios may be reported: the machine was idle before the start, or
# DRUMLAB_BENCH_ALLOW_LOAD=1 (then with a warning). Otherwise prints why not and fails.
bench_ratio_allowed() {
  [[ $bench_idle == 1 ]] && return 0
  if [[ "${DRUMLAB_BENCH_ALLOW_LOAD:-0}" == 1 ]]; then
    echo "WARNING (DRUMLAB_BENCH_ALLOW_LOAD=1): the 1-minute load was above $BENCH_MAX_LOAD before the start; these" \
      "ratios measure the scheduler as much as the codes."
    return 0
  fi
  echo "NO RATIO: the 1-minute load average was above $BENCH_MAX_LOAD before the start (the machine was not idle); the" \
    "rates and times above are not results. Rerun on an idle machine, or set DRUMLAB_BENCH_ALLOW_LOAD=1."
  return 1
}
