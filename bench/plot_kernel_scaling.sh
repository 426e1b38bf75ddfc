#!/usr/bin/env bash
# The cost as the drum grows (issue 26 item 3), from the logs of bench/run_kernel_bench.sh: per
# drum size and shape, the median rate over the runs of drumlab on 1 and 2 threads and LIGGGHTS on
# 1 and 2 ranks, per core, as a table (TSV) and a plot (SVG, gnuplot).
#
#   bench/plot_kernel_scaling.sh OUT_PREFIX LOG...    writes OUT_PREFIX.tsv and OUT_PREFIX.svg
#
# A log is read as data: only its "== N particles (SHAPE)" headers and "drumlab n=N threads=T
# rate=R" / "LIGGGHTS n=N ranks=K rate=R" lines are used, each value checked to be a number.
set -euo pipefail
[[ $# -ge 2 ]] || { echo "usage: $0 OUT_PREFIX LOG..." >&2; exit 2; }
out="$1"
shift
command -v gnuplot > /dev/null || { echo "error: gnuplot not found (Debian package gnuplot-nox)" >&2; exit 2; }
python3 - "$out.tsv" "$@" <<'PY'
import re, statistics, sys
out, logs = sys.argv[1], sys.argv[2:]
rates = {}  # (shape, n, code, cores) -> [rate]
for log in logs:
    shape = None
    for number, line in enumerate(open(log, encoding="utf-8", errors="replace"), 1):
        m = re.match(r"== (\d+) particles \((wide|deep)\)", line)
        if m:
            shape = m.group(2)
            continue
        m = re.match(r"(drumlab|LIGGGHTS) +n=(\d+) (?:threads|ranks)=(\d+) rate=([0-9.eE+-]+)\b", line)
        if not m:
            continue
        if shape is None:
            sys.exit(f"{log}:{number}: a rate before any '== N particles (SHAPE)' header")
        code, n, cores, rate = m.group(1).lower(), int(m.group(2)), int(m.group(3)), float(m.group(4))
        rates.setdefault((shape, n, code, cores), []).append(rate)
if not rates:
    sys.exit("no rates found in " + ", ".join(logs))
with open(out, "w") as f:
    f.write("shape\tparticles\tcode\tcores\truns\tmedian_particle_steps_per_s\tper_core\n")
    # One series (shape, code, cores) after the other, by size: the plot joins consecutive rows.
    for (shape, n, code, cores), v in sorted(rates.items(), key=lambda kv: (kv[0][0], kv[0][2], kv[0][3], kv[0][1])):
        med = statistics.median(v)
        f.write(f"{shape}\t{n}\t{code}\t{cores}\t{len(v)}\t{med:.4g}\t{med / cores:.4g}\n")
PY
gnuplot <<GP
set terminal svg size 820,460 font "sans,12"
set output "$out.svg"
set datafile separator "\t"
set logscale x
set xrange [500:130000]
set xlabel "particles (wide: D = 0.25 m sqrt(N/800), 12.7 mm; deep: 0.25 m, N/800 x 12.7 mm)"
set yrange [0:*]
set ylabel "particle-steps/s per core"
set format y "%.1te%T"
set key inside top right
set grid
f = "$out.tsv"
plot f using (strcol(1) eq "wide" && strcol(3) eq "drumlab" && \$4 == 1 ? \$2 : 1/0):7 with linespoints lw 2 pt 7 title "drumlab, 1 thread", \
     f using (strcol(1) eq "wide" && strcol(3) eq "drumlab" && \$4 == 2 ? \$2 : 1/0):7 with linespoints lw 2 pt 5 title "drumlab, 2 threads", \
     f using (strcol(1) eq "wide" && strcol(3) eq "liggghts" && \$4 == 1 ? \$2 : 1/0):7 with linespoints lw 2 pt 6 title "LIGGGHTS, 1 rank", \
     f using (strcol(1) eq "wide" && strcol(3) eq "liggghts" && \$4 == 2 ? \$2 : 1/0):7 with linespoints lw 2 pt 4 title "LIGGGHTS, 2 ranks", \
     f using (strcol(1) eq "deep" && strcol(3) eq "drumlab" ? \$2 : 1/0):7 with points pt 9 ps 1.5 title "drumlab, deep drum", \
     f using (strcol(1) eq "deep" && strcol(3) eq "liggghts" ? \$2 : 1/0):7 with points pt 8 ps 1.5 title "LIGGGHTS, deep drum"
GP
echo "wrote $out.tsv and $out.svg"
