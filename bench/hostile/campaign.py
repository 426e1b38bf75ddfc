#!/usr/bin/env python3
"""A hostile user's campaign against the drumlab executable (issue 15's report).

Every case runs `drumlab` in its own process with a wall-clock bound and an address-space bound,
and is classified by what came back:

  refused        exit 1 or 2 with an error that names the input (file, key or option)
  accepted       exit 0 with every number in the outputs finite and physical
  crash          killed by a signal (SIGSEGV, SIGABRT, ...)
  hang           still running at the wall-clock bound
  memory         hit the address-space bound, or bad_alloc, or peak RSS over the memory bound
  silent wrong   exit 0 although the input is invalid by construction (a NaN, an infinity, a
                 string where a number belongs), or exit 0 with a non-finite or unphysical number
                 in the outputs
  unnamed        refused, but the message names neither the file nor the key nor the option

A write through a link planted in --out to a file outside it, and a name from the data that made a
path outside --out, are silent wrong results too. A case sent a signal (the `signals` family) is
refused when it ends with 128 + N, names the signal and has it in drumlab.log; ended by the signal
itself (no message, nothing logged) it is unnamed.

Families (issue 15): camera files, config values, curves files, report folder names; (issue 27):
links in --out, names as paths, non-regular files (FIFO, /dev/zero, a directory) wherever a file
is read, options (counts and coordinates), nesting (JSON and TOML), signals (SIGINT, SIGTERM,
SIGHUP, and the rerun in the folder left behind), resource limits (`ulimit -f`).

Inputs are made by drumlab itself (synth frames, a small drum config); nothing from outside the
repository is needed. Usage:

  bench/hostile/campaign.py BUILD/drumlab WORKDIR [--seed N] [--quick] [--only FAMILY,...] [--subset ci]

`--subset ci` is the robustness subset ctest runs (tests/robustness/CMakeLists.txt): a few cases of
every family, spread over it (CI_SUBSET), with --quick, in about a minute on 2 cores.

Prints one line per class, a table of counts, and writes WORKDIR/cases.jsonl (one line per case:
class, command, exit status, peak RSS, wall seconds, first error line). Exit status 1 when any
case is a crash, hang, memory, silent wrong or unnamed.
"""
import argparse
import json
import math
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib

WALL_S = 120             # a case still running then is a hang (valid tiny runs take ~2 s idle, ~40 s on a loaded box)
ADDRESS_SPACE = 16 << 30  # RLIMIT_AS of each case
RSS_BOUND = 2 << 30      # peak resident memory a case of these sizes may use

# --subset ci: of each family (the longest prefix of its name here) every STRIDE-th case, at most
# CAP of them. The strides spread the sample over a family's inputs (keys, values, commands,
# files, signals, limits); a family not named runs its first case.
CI_SUBSET = {  # family prefix: (stride, cap)
    "camera file": (19, 3), "config number": (53, 4), "config string": (37, 3), "config override": (3, 3),
    "curves file (cell)": (43, 4), "links in --out": (3, 5), "names as paths (condition)": (2, 3),
    "non-regular file": (2, 5), "options": (4, 11), "nesting": (2, 3), "signals": (2, 3),
    "resource limits": (4, 4),
}

BAD = "bad"       # invalid by construction: exit 0 is a silent wrong result
ANY = "any"       # may be valid: accepted or refused, but never crash/hang/memory/unphysical output

# A drum that runs in about a second: 40 particles, 0.1 s settle + 0.1 s window, 10 s of replay.
TINY = ["particles.count=40", "drum.inner_diameter_m=0.08", "thermal.window_start_s=0.1",
        "thermal.window_length_s=0.1", "run.duration_s=10", "run.threads=1"]


def limit(extra=()):
    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))
        for which, value in extra:
            resource.setrlimit(which, (value, value))
        os.setsid()
    return apply


def run(exe, args, cwd, wall_s=WALL_S, rlimits=(), signal_after=None):
    """(status, peak_rss_bytes, wall_s, output); status is -N for signal N, None for a hang.

    `rlimits`: (resource, value) pairs set in the child; `signal_after`: (seconds, signal) sent once
    the child has run that long."""
    start = time.monotonic()
    with tempfile.TemporaryFile() as log:
        p = subprocess.Popen([exe, "-q"] + args, cwd=cwd, stdout=log, stderr=subprocess.STDOUT,
                             preexec_fn=limit(rlimits))
        status, rss, signalled = None, 0, False
        while True:
            pid, st, usage = os.wait4(p.pid, os.WNOHANG)
            if pid == p.pid:  # wait4 gives this child's own peak RSS
                status = -os.WTERMSIG(st) if os.WIFSIGNALED(st) else os.WEXITSTATUS(st)
                rss = usage.ru_maxrss * 1024
                p.returncode = status
                break
            if signal_after and not signalled and time.monotonic() - start > signal_after[0]:
                os.kill(p.pid, signal_after[1])
                signalled = True
            if time.monotonic() - start > wall_s:
                os.killpg(p.pid, signal.SIGKILL)
                _, _, usage = os.wait4(p.pid, 0)
                p.returncode = -9
                rss = usage.ru_maxrss * 1024
                break
            time.sleep(0.01)
        log.seek(0)
        out = log.read()
    return status, rss, time.monotonic() - start, out.decode("utf-8", "replace")


def finite_numbers(obj):
    if isinstance(obj, float):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from finite_numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from finite_numbers(v)


def outputs_sane(out_dir):
    """'' when every number drumlab wrote is finite and every temperature physical, else why."""
    for root, _, files in os.walk(out_dir):
        for f in files:
            path = os.path.join(root, f)
            if f.endswith(".json"):
                try:
                    with open(path, encoding="utf-8") as fh:
                        doc = json.load(fh, parse_constant=lambda c: float(c))
                except ValueError as e:
                    return f"{path}: not JSON ({e})"
                for x in finite_numbers(doc):
                    if not math.isfinite(x):
                        return f"{path}: non-finite number {x}"
            elif f.endswith(".csv"):
                with open(path, encoding="utf-8", errors="replace") as fh:
                    header = None
                    for line in fh:
                        if line.startswith("#"):
                            continue
                        cells = line.strip().split(",")
                        if header is None:
                            header = cells
                            continue
                        for name, cell in zip(header, cells):
                            try:
                                x = float(cell)
                            except ValueError:
                                continue
                            if not math.isfinite(x):
                                return f"{path}: non-finite {name} = {cell}"
                            if name.endswith("_K") and "rise" not in name and "std" not in name and not 0 < x < 1e4:
                                return f"{path}: {name} = {cell} is no temperature"
    return ""


class Campaign:
    def __init__(self, exe, work, subset=None):
        self.exe = os.path.abspath(exe)
        self.work = os.path.abspath(work)
        self.results = []
        self.counter = 0
        self.subset = subset  # {family prefix: (stride, cap)}, or None for every case
        self.seen = {}        # family: cases offered so far

    def skipped(self, family):
        """True when the subset leaves this case of `family` out."""
        if self.subset is None:
            return False
        prefix = max((p for p in self.subset if family.startswith(p)), key=len, default=None)
        stride, cap = self.subset[prefix] if prefix else (1, 1)
        k = self.seen.get(family, 0)
        self.seen[family] = k + 1
        return k % stride != 0 or k // stride >= cap

    def case(self, family, expect, args, names, out_dir, keep_out=False, victims=(), wall_s=WALL_S, rlimits=(),
             signal_after=None, logged=None):
        """Runs one case. `names`: strings of which one must appear in a refusal's message.

        `victims`: files outside --out whose content must be what it was (a write through a link is a
        silent wrong result); `keep_out`: the output folder is prepared by the caller; `logged`: a
        file that must hold the refusal's message too (the folder log of an interrupted run)."""
        if self.skipped(family):
            return None
        self.counter += 1
        if not keep_out:
            shutil.rmtree(out_dir, ignore_errors=True)
        canary = os.path.join(self.work, "PWNED")
        before = {v: open(v, "rb").read() for v in victims}
        status, rss, wall, output = run(self.exe, args, self.work, wall_s, rlimits, signal_after)
        spoiled = [v for v in victims if not os.path.exists(v) or open(v, "rb").read() != before[v]]
        escaped = os.path.join(self.work, "ESCAPED")
        first = next((l for l in output.splitlines() if "error" in l), output.strip().splitlines()[-1:] or [""])
        first = first if isinstance(first, str) else (first[0] if first else "")
        if os.path.exists(canary):
            cls = "silent wrong"
            first = "a command from the input ran (PWNED exists)"
            os.remove(canary)
        elif spoiled:
            cls, first = "silent wrong", f"wrote through a link to {spoiled[0]}"
        elif os.path.exists(escaped):
            cls, first = "silent wrong", "a name from the data made a path outside --out (ESCAPED exists)"
            shutil.rmtree(escaped, ignore_errors=True)
        elif status is None:
            cls = "hang"
        elif signal_after and status == -signal_after[1]:
            cls = "unnamed"  # the signal's default action: ended with no message, nothing logged
        elif status < 0:
            cls = "crash"
        elif "bad_alloc" in output or "out of memory" in output.lower() or rss > RSS_BOUND:
            cls = "memory"
        elif status == 0:
            why = outputs_sane(out_dir) if os.path.isdir(out_dir) else ""
            if expect == BAD:
                cls, first = "silent wrong", "accepted an invalid input"
            elif why:
                cls, first = "silent wrong", why
            else:
                cls = "accepted"
        elif status in (1, 2):
            cls = "refused" if any(n in output for n in names) else "unnamed"
        elif signal_after and status == 128 + signal_after[1]:
            # Ended by the signal it was sent, as an error: named on stderr and in the folder log.
            in_log = logged is not None and os.path.exists(logged) and \
                any(n in open(logged, encoding="utf-8", errors="replace").read() for n in names)
            cls = "refused" if any(n in output for n in names) and in_log else "unnamed"
        else:
            cls = "crash"  # exit codes other than 0, 1, 2 are not part of the contract
        rec = {"family": family, "class": cls, "status": status, "rss_MB": round(rss / 2**20),
               "wall_s": round(wall, 2), "args": args, "message": first[:300]}
        self.results.append(rec)
        with open(os.path.join(self.work, "cases.jsonl"), "a") as fh:  # kept if the campaign is stopped
            fh.write(json.dumps(rec) + "\n")
        return rec

    # --- families ---------------------------------------------------------------------------
    def config_values(self, quick):
        cfg_dir = os.path.join(self.work, "config")
        drum = os.path.join(os.path.dirname(__file__), "..", "..", "data", "paper", "drum.toml")
        drum = os.path.abspath(drum)
        base = os.path.join(cfg_dir, "base")
        status, _, _, out = run(self.exe, ["simulate", drum, "--out", base] + sum((["--set", s] for s in TINY), []),
                                self.work)
        if status != 0:
            raise SystemExit(f"the tiny base run failed: {out}")
        with open(os.path.join(base, "config.toml"), "rb") as fh:
            cfg = tomllib.load(fh)
        leaves = []

        def walk(prefix, node):
            for k, v in node.items():
                key = f"{prefix}.{k}" if prefix else k
                if isinstance(v, dict):
                    walk(key, v)
                else:
                    leaves.append((key, v))
        walk("", cfg)
        numbers = [(k, v) for k, v in leaves if isinstance(v, (int, float)) and not isinstance(v, bool)]
        strings = [(k, v) for k, v in leaves if isinstance(v, str)]
        bad_numbers = ["nan", "inf", "-inf", "'banana'", "true"]
        edge_numbers = ["-1", "0", "1e308", "-1e308", "1e-308", "9223372036854775807"]
        if quick:
            numbers = numbers[::4]
        out = os.path.join(cfg_dir, "case")
        for key, _ in numbers:
            for v in bad_numbers + edge_numbers:
                args = ["simulate", drum, "--out", out] + sum((["--set", s] for s in TINY), [])
                args += ["--set", f"{key}={v}"]
                # A refusal names the key, or the key it contradicts (`key \`...\``).
                self.case("config number", BAD if v in bad_numbers else ANY, args, [key, "key `"], out)
        hostile_strings = ["''", "'$(touch PWNED)'", "'`touch PWNED`'", "'a\\nsystem(\"touch PWNED\")'",
                           "'../../../../etc/passwd'", "'" + "x" * 5000 + "'"]
        for key, _ in strings:
            for v in hostile_strings:
                args = ["simulate", drum, "--out", out] + sum((["--set", s] for s in TINY), [])
                args += ["--set", f"{key}={v}"]
                # ... or the file a path names, as the message quotes it.
                self.case("config string", ANY, args, [key, "key `", v.strip("'")[:40]], out)
        # Keys that do not exist, or are malformed overrides.
        for s in ["drum.rpmm=15", "drum=1", "=1", "drum.rpm", "drum.rpm==1", "[drum]", "a." * 2000 + "b=1"]:
            args = ["simulate", drum, "--out", out, "--set", s]
            self.case("config override", BAD, args, [s[:40], "--set"], out)

    def camera_files(self, quick, rng):
        frames = os.path.join(self.work, "frames")
        status, _, _, out = run(self.exe, ["synth", "frames", "--format", "all", "--every-s", "300",
                                           "--duration-s", "600", "--width", "64", "--height", "48",
                                           "--drum", "32,24,20", "--out", frames], self.work)
        if status != 0:
            raise SystemExit(f"synth frames failed: {out}")
        files = []
        for root, _, names in os.walk(frames):
            for n in sorted(names):
                if n not in ("summary.json", "truth.csv", ".drumlab.lock"):
                    files.append(os.path.join(root, n))
        files.sort()
        mutants = os.path.join(self.work, "mutants")
        os.makedirs(mutants, exist_ok=True)
        out = os.path.join(self.work, "import")
        per_file = 12 if quick else 40
        for path in files:
            data = open(path, "rb").read()
            ext = os.path.splitext(path)[1]
            variants = []
            for k in range(per_file // 4):  # truncations
                variants.append(("truncated", data[: rng.randrange(0, len(data))]))
            for k in range(per_file // 2):  # bit flips
                b = bytearray(data)
                for _ in range(rng.choice([1, 2, 4, 16, 64])):
                    i = rng.randrange(len(b))
                    b[i] ^= 1 << rng.randrange(8)
                variants.append(("bit-flipped", bytes(b)))
            for k in range(per_file - len(variants)):  # a run of 0x00 or 0xFF (lengths, sizes, counts)
                b = bytearray(data)
                i = rng.randrange(len(b))
                n = rng.choice([2, 4, 8, 64])
                b[i:i + n] = bytes([rng.choice([0, 0xFF])]) * min(n, len(b) - i)
                variants.append(("overwritten", bytes(b)))
            for k, (kind, blob) in enumerate(variants):
                m = os.path.join(mutants, f"{os.path.basename(os.path.dirname(path))}-{k}{ext}")
                with open(m, "wb") as fh:
                    fh.write(blob)
                args = ["import", m, "--roi", "24,18,16,12", "--out", out]
                if ext == ".csv":
                    args.append("--csv-kelvin") if "kelvin" in path else None
                self.case(f"camera file ({kind})", ANY, args, [m], out)
                os.remove(m)

    def curves_files(self, rng):
        d = os.path.join(self.work, "curves")
        os.makedirs(d, exist_ok=True)
        drum = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "data", "paper", "drum.toml"))
        good = ("condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n"
                "rpm15_n40,15,40,0,0,0.1,3\nrpm15_n40,15,40,900,1,0.1,3\nrpm15_n40,15,40,1800,2,0.1,3\n")
        job = (f'name = "hostile"\ndrum_config = "{drum}"\n[experiments.rpm15_n40]\ncurves = "curves.csv"\n'
               'rpm = 15\nparticles = 40\n[lambda]\nmode = "fixed"\nvalue = 0.3\n')
        lines = good.splitlines()
        cells = ["nan", "inf", "-1", "1e308", "", "x", "1,2", "\x00", "\xff", '"', "1e-400", "0x10"]
        variants = []
        for row in range(1, len(lines)):
            for col in range(7):
                for c in cells:
                    parts = lines[row].split(",")
                    parts[col] = c
                    v = lines[:]
                    v[row] = ",".join(parts)
                    variants.append(("cell", "\n".join(v) + "\n"))
        variants += [("header", good.replace("temperature_rise_K", "rise")), ("empty", ""),
                     ("no rows", lines[0] + "\n"), ("duplicate time", good + lines[2] + "\n"),
                     ("descending", "\n".join([lines[0], lines[3], lines[2], lines[1]]) + "\n"),
                     ("ddof", "# std ddof=banana\n" + good), ("crlf", good.replace("\n", "\r\n")),
                     ("bom", "\ufeff" + good)]
        out = os.path.join(self.work, "calibrate")
        for kind, text in variants:
            with open(os.path.join(d, "curves.csv"), "w", encoding="utf-8", errors="surrogateescape") as fh:
                fh.write(text)
            with open(os.path.join(d, "job.toml"), "w") as fh:
                fh.write(job)
            # The first valid job runs the drum and stores its window; the others reuse it, so
            # the case exercises reading the job and the curves, not the DEM.
            self.case(f"curves file ({kind})", ANY,
                      ["calibrate", os.path.join(d, "job.toml"), "--out", out, "--set", "algorithm.max_evaluations=1",
                       "--drum-set", "particles.count=40", "--drum-set", "drum.inner_diameter_m=0.08",
                       "--drum-set", "thermal.window_start_s=0.1", "--drum-set", "thermal.window_length_s=0.1"],
                      ["curves.csv", "job.toml"], out)

    def report_folders(self):
        base = os.path.join(self.work, "report-src")
        names = ['rpm35_n800\nsystem("touch PWNED") #', "rpm35_n800$(touch PWNED)", "rpm35_n800`touch PWNED`",
                 "<script>alert(1)</script>", "rpm35_n800\"; touch PWNED; \"", "rpm\xff\xfe_n800", "-rf",
                 "rpm35_n800' + system('touch PWNED') + '"]
        for n in names:
            job = os.path.join(base, "job")
            shutil.rmtree(job, ignore_errors=True)
            sims = os.path.join(job, "simulations")
            os.makedirs(sims)
            # A simulation folder with a hostile name and a summary that is not a drumlab one.
            try:
                os.makedirs(os.path.join(sims, n.encode("utf-8", "surrogateescape").decode("utf-8", "surrogateescape")))
            except (OSError, UnicodeError):
                continue
            self.case("report folder name", ANY, ["report", job], [job], os.path.join(job, "report"))


    # --- issue 27: the second round ---------------------------------------------------------
    def tiny_drum(self):
        """A drum config file of the tiny run (the base of the config family), made once."""
        path = os.path.join(self.work, "tiny.toml")
        if not os.path.exists(path):
            drum = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "data", "paper", "drum.toml"))
            base = os.path.join(self.work, "tiny-base")
            status, _, _, out = run(self.exe, ["simulate", drum, "--out", base] + sum((["--set", s] for s in TINY), []),
                                    self.work)
            if status != 0:
                raise SystemExit(f"the tiny base run failed: {out}")
            shutil.copy(os.path.join(base, "config.toml"), path)
        return path

    def recording(self):
        frames = os.path.join(self.work, "rec")
        if not os.path.isdir(frames):
            status, _, _, out = run(self.exe, ["synth", "frames", "--format", "csv", "--every-s", "600",
                                               "--duration-s", "1800", "--width", "64", "--height", "48",
                                               "--drum", "32,24,20", "--out", frames], self.work)
            if status != 0:
                raise SystemExit(f"synth frames failed: {out}")
        return sorted(os.path.join(root, n) for root, _, names in os.walk(frames) for n in names
                      if n.endswith(".csv") and n != "truth.csv")

    def job(self, d, names=("rpm15_n40",), csv_names=None, drum=None):
        os.makedirs(d, exist_ok=True)
        csv_names = csv_names or names
        rows = "".join(f"{c},15,40,0,0,0.1,3\n{c},15,40,900,1,0.1,3\n{c},15,40,1800,2,0.1,3\n" for c in csv_names)
        with open(os.path.join(d, "curves.csv"), "w", encoding="utf-8", errors="surrogateescape") as fh:
            fh.write("condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n" + rows)
        text = f'name = "hostile"\ndrum_config = "{drum or self.tiny_drum()}"\n'
        for n, c in zip(names, csv_names):
            key = json.dumps(n)  # a TOML basic string is a JSON string
            text += f'[experiments.{key}]\ncurves = "curves.csv"\ncondition = {json.dumps(c)}\nrpm = 15\nparticles = 40\n'
        text += '[lambda]\nmode = "fixed"\nvalue = 0.3\n[algorithm]\nmax_evaluations = 1\n'
        with open(os.path.join(d, "job.toml"), "w", encoding="utf-8", errors="surrogateescape") as fh:
            fh.write(text)
        return os.path.join(d, "job.toml")

    def links_in_out(self):
        """A symbolic link planted in --out, where drumlab writes a file, to a user's file outside."""
        victim = os.path.join(self.work, "victim.txt")
        rec = self.recording()
        tiny = self.tiny_drum()
        job = self.job(os.path.join(self.work, "links-job"))
        out = os.path.join(self.work, "links-out")
        cases = [(["simulate", tiny, "--out", out], n) for n in
                 (".drumlab.lock", "drumlab.log", "snapshots.h5", "timeseries.csv", "summary.json", "results.h5",
                  f"summary.json.{os.getpid()}.tmp")]
        cases += [(["import", rec[0], "--roi", "24,18,16,12", "--out", out], n) for n in
                  (".drumlab.lock", "drumlab.log", "roi.csv", "roi.h5")]
        cases += [(["calibrate", job, "--out", out], n) for n in ("evaluations.jsonl", "drumlab.log")]
        for args, name in cases:
            with open(victim, "w") as fh:
                fh.write("a user's file\n")
            shutil.rmtree(out, ignore_errors=True)
            os.makedirs(out)
            os.symlink(victim, os.path.join(out, name))
            self.case("links in --out", ANY, args, [name], out, keep_out=True, victims=[victim])

    def names_as_paths(self):
        """Experiment and condition names from a job file and a curves CSV that are paths."""
        escape = os.path.join(self.work, "ESCAPED")
        rel = os.path.relpath(escape, os.path.join(self.work, "names-out", "simulations"))
        for kind, names in [("condition", [rel + "/x"]), ("condition", ["../ESCAPED"]), ("condition", [escape]),
                            ("condition", ["a\tb"]), ("condition", [".."]), ("experiment", ["rpm1.5_n40"])]:
            d = os.path.join(self.work, "names-job")
            shutil.rmtree(d, ignore_errors=True)
            # The dotted experiment name is valid: it must run end to end.
            csv = names if kind == "condition" else ["rpm15_n40"]
            self.job(d, names=names if kind == "experiment" else ["rpm15_n40"], csv_names=csv)
            out = os.path.join(self.work, "names-out")
            self.case(f"names as paths ({kind})", ANY if kind == "experiment" else BAD,
                      ["reproduce", "--data", d, "--out", out], ["curves.csv", "job.toml", "condition"], out,
                      wall_s=600)

    def non_regular_files(self):
        """A FIFO, /dev/zero or a directory where drumlab reads a file: refused by name, never waited on."""
        d = os.path.join(self.work, "nonreg")
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        fifo = os.path.join(d, "fifo")
        os.mkfifo(fifo)
        folder = os.path.join(d, "folder")
        os.makedirs(folder)
        tiny = self.tiny_drum()
        rec = self.recording()
        out = os.path.join(self.work, "nonreg-out")
        for path, what in [(fifo, "FIFO"), ("/dev/zero", "device"), (folder, "directory")]:
            frames = os.path.join(d, "frames-" + what)
            os.makedirs(frames, exist_ok=True)
            manifest = os.path.join(frames, "recording.toml")
            if not os.path.lexists(manifest):
                os.symlink(path, manifest)
            frames_job = os.path.join(d, "frames-job-" + what + ".toml")
            with open(frames_job, "w") as fh:
                fh.write(f'name = "x"\ndrum_config = "{tiny}"\n[experiments.c]\nframes = "{frames}"\nrpm = 15\n'
                         f'particles = 40\n[lambda]\nmode = "fixed"\nvalue = 0.3\n')
            report_job = os.path.join(d, "report-" + what)
            os.makedirs(os.path.join(report_job, "simulations", "c"), exist_ok=True)
            for f in ("summary.json", "results.h5"):
                target = os.path.join(report_job, "simulations", "c", f)
                if not os.path.lexists(target):
                    os.symlink(path, target)
            cases = [
                ["simulate", path, "--out", out],
                ["calibrate", path, "--out", out],
                ["simulate", tiny, "--window", path, "--out", out],
                ["simulate", tiny, "--set", f"run.restart_from='{path}'", "--out", out],
                ["synth", "frames", "--format", "csv", "--every-s", "900", "--bed-curve", path, "--out", out],
                ["synth", "frames", "--format", "csv", "--every-s", "900", "--particles", path, "--out", out],
                ["import", path, "--roi", "24,18,16,12", "--out", out],
                ["calibrate", frames_job, "--out", out],
                ["report", report_job],
            ]
            for args in cases:
                self.case(f"non-regular file ({what})", BAD if args[0] != "report" else ANY, args,
                          [path, "recording.toml", "summary.json", "results.h5"],
                          out if args[0] != "report" else os.path.join(report_job, "report"), wall_s=30)

    def options(self):
        """Counts and coordinates from the command line."""
        tiny = self.tiny_drum()
        rec = self.recording()
        out = os.path.join(self.work, "options-out")
        job = self.job(os.path.join(self.work, "options-job"))
        imp = ["import", rec[0], "--out", out]
        cases = []
        for t in ["1000000", "-1", "2147483648", "1e3", "nan"]:
            cases += [(["simulate", tiny, "--threads", t, "--out", out], "--threads"),
                      (imp + ["--roi", "24,18,16,12", "--threads", t], "--threads"),
                      (["calibrate", job, "--threads", t, "--out", out], "--threads")]
        for roi in ["0,0,4294967300,10", "0,0,-1,10", "1e308,0,4,4", "nan,0,4,4", "poly:0,0;nan,1;2,2",
                    "poly:0,0;1e308,1;2,2", "poly:" + ";".join(["1,1"] * 3), "0,0,4,4,4"]:
            cases.append((imp + ["--roi", roi], "ROI"))
        for drum in ["1e308,1e308,1e308", "nan,24,20", "32,24,-1", "32,24,1e9"]:
            cases.append((imp + ["--roi", "24,18,16,12", "--drum", drum], "drum"))
            cases.append((["synth", "frames", "--format", "csv", "--every-s", "900", "--drum", drum, "--out", out],
                          "drum"))
        for w in ["0", "-1", "100000", "4294967296"]:
            cases.append((["synth", "frames", "--format", "csv", "--every-s", "900", "--width", w, "--out", out],
                          "width"))
        for dist in ["1e30", "-1", "nan", "inf"]:
            cases.append((["thermography", "emissivity", rec[0], "--roi", "24,18,4,4", "--reference-roi", "4,4,4,4",
                           "--distance-m", dist], "distance"))
        cases.append((["thermography", "reflected", rec[0], "--roi", "24,18,4,4", "--frame", "18446744073709551615"],
                      "--frame"))
        cases.append((imp + ["--roi", "24,18,16,12", "--every-s", "300", "--condition", "a\nforged,15,40,0,99,0,3",
                             "--rpm", "15", "--particles", "40", "--curves-csv", os.path.join(out, "c.csv")],
                      "--condition"))
        for args, named in cases:
            bad = not (named == "ROI" and args[-1] == "poly:" + ";".join(["1,1"] * 3))
            self.case("options", BAD if bad else ANY, args, [named, args[-1][:20]], out, wall_s=60)

    def nesting(self):
        """Nesting without end: JSON under `report`, TOML arrays and inline tables in a config."""
        d = os.path.join(self.work, "nesting")
        shutil.rmtree(d, ignore_errors=True)
        out = os.path.join(self.work, "nesting-out")
        for depth in [100, 10000, 2000000]:
            job = os.path.join(d, f"job{depth}")
            sim = os.path.join(job, "simulations", "c")
            os.makedirs(sim)
            with open(os.path.join(sim, "summary.json"), "w") as fh:
                fh.write("[" * depth + "]" * depth)
            self.case("nesting (JSON)", ANY, ["report", job], ["summary.json"], os.path.join(job, "report"))
            cfg = os.path.join(d, f"nested{depth}.toml")
            with open(cfg, "w") as fh:
                fh.write("a = " + "[" * depth + "]" * depth + "\n")
            self.case("nesting (TOML)", BAD, ["simulate", cfg, "--out", out], [cfg], out)
            with open(cfg, "w") as fh:
                fh.write("a = " + "{b = " * depth + "1" + "}" * depth + "\n")
            self.case("nesting (TOML)", BAD, ["simulate", cfg, "--out", out], [cfg], out)

    def signals(self):
        """SIGINT, SIGTERM and SIGHUP during a run: an error that names the signal, logged, and the
        folder reruns cleanly."""
        drum = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "data", "paper", "drum.toml"))
        out = os.path.join(self.work, "signals-out")
        long_run = ["simulate", drum, "--set", "particles.count=200", "--set", "run.threads=1", "--out", out]
        for sig, name in [(signal.SIGINT, "SIGINT"), (signal.SIGTERM, "SIGTERM"), (signal.SIGHUP, "SIGHUP")]:
            # From 1 s on: a signal that arrives before main() has installed the handlers (during
            # start-up; one SIGHUP at 0.3 s on the loaded machine did) takes its default action.
            for after in (1.0, 3.0):
                self.case("signals", ANY, long_run, [name], out, signal_after=(after, sig),
                          logged=os.path.join(out, "drumlab.log"))
                # The folder left behind takes the next run (a short one) as if it were new.
                rerun = ["simulate", self.tiny_drum(), "--out", out]
                self.case("signals (rerun)", ANY, rerun, [out], out, keep_out=True)

    def resource_limits(self):
        """A file-size limit (`ulimit -f`) that each command's outputs pass."""
        tiny = self.tiny_drum()
        rec = self.recording()
        job = self.job(os.path.join(self.work, "limits-job"))
        out = os.path.join(self.work, "limits-out")
        for limit_bytes in (4096, 65536, 1 << 20):
            for args in (["simulate", tiny, "--out", out], ["import", rec[0], "--roi", "24,18,16,12", "--out", out],
                         ["synth", "frames", "--format", "csv", "--every-s", "300", "--out", out],
                         ["calibrate", job, "--out", out], ["reproduce", "--data", os.path.dirname(job), "--out", out]):
                self.case("resource limits (file size)", ANY, args, [out, "File too large"], out,
                          rlimits=[(resource.RLIMIT_FSIZE, limit_bytes)], wall_s=600)

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("drumlab")
    ap.add_argument("work")
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", default="", help="comma-separated families: camera, curves, report, config, links, "
                                                "names, nonregular, options, nesting, signals, limits")
    ap.add_argument("--subset", choices=["ci"], help="ci: a few cases of every family (CI_SUBSET), with --quick")
    a = ap.parse_args()
    a.quick = a.quick or a.subset == "ci"
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    c = Campaign(a.drumlab, a.work, CI_SUBSET if a.subset == "ci" else None)
    rng = random.Random(a.seed)
    t0 = time.monotonic()
    runs = {"camera": lambda: c.camera_files(a.quick, rng), "curves": lambda: c.curves_files(rng),
                "report": c.report_folders, "config": lambda: c.config_values(a.quick), "links": c.links_in_out,
                "names": c.names_as_paths, "nonregular": c.non_regular_files, "options": c.options,
                "nesting": c.nesting, "signals": c.signals, "limits": c.resource_limits}
    for name in (a.only.split(",") if a.only else runs):
        runs[name]()
    classes = ["refused", "accepted", "crash", "hang", "memory", "silent wrong", "unnamed"]
    families = sorted({r["family"] for r in c.results})
    print(f"{'family':28s} {'cases':>6s} " + " ".join(f"{k:>12s}" for k in classes))
    for f in families + ["all"]:
        rs = [r for r in c.results if f in ("all", r["family"])]
        print(f"{f:28s} {len(rs):6d} " + " ".join(f"{sum(r['class'] == k for r in rs):12d}" for k in classes))
    worst = max((r["rss_MB"] for r in c.results), default=0)
    print(f"peak RSS of the children: {worst} MB; wall {time.monotonic() - t0:.0f} s; seed {a.seed}")
    bad = [r for r in c.results if r["class"] in ("crash", "hang", "memory", "silent wrong", "unnamed")]
    for r in bad[:40]:
        print(f"  {r['class']}: {' '.join(r['args'])[:200]!r} -> {r['status']}: {r['message']!r}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
