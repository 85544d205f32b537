#!/usr/bin/env python3
"""The data path end to end: `phongfit fit` of the example scene from a CSV and from an .npz of
the same rows, at each size, with each binary given (e.g. before and after a change), interleaved
so that a loaded machine slows every configuration alike. Prints one table row per binary, size and
format: medians over the repeats of the process's wall time, fit.seconds (the search and the solve)
and their ratio, the peak RSS (and bytes a sample above the start-up's), and a stage breakdown:
start-up (`phongfit --version`), read + build (`phongfit check`, which reads the file into the fit's
arrays in one pass, less start-up), solve (fit.seconds) and the rest (the fit's other work and
writing the material: wall − check − solve).

    bench/data_path.py --phongfit build/phongfit [--before OLD] [--sizes 1e6 1e7] [--repeats 3]
                       [--formats csv npz] [--pause SECONDS]

--pause sleeps before each fit and each check: on a virtual machine whose host takes back the
memory a guest has freed (free page reporting, as on the machines here), every page a run then
writes costs the host a fault as well, which is the case of a fit run after a pause. Without it
the runs follow each other and mostly reuse memory the guest still holds.

Sample files are made once with `phongfit synth` (seed 1) in --dir (default build/bench-data).
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, "data", "example", "scene.json")
MATERIAL = os.path.join(ROOT, "data", "example", "material.json")


def timed(argv):
    """Wall seconds and peak RSS (KiB) of one run, by /usr/bin/time -v."""
    result = subprocess.run(["/usr/bin/time", "-v"] + argv, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    if result.returncode not in (0, 1):
        sys.exit(f"{' '.join(argv)}: exit {result.returncode}\n{result.stderr}")
    wall = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", result.stderr)
    hours, minutes, seconds = wall.groups()
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", result.stderr).group(1))
    return int(hours or 0) * 3600 + int(minutes) * 60 + float(seconds), rss


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--phongfit", default=os.path.join(ROOT, "build", "phongfit"))
    parser.add_argument("--before", help="another phongfit binary, measured beside it")
    parser.add_argument("--sizes", nargs="+", default=["1e6", "1e7"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--dir", default=os.path.join(ROOT, "build", "bench-data"))
    parser.add_argument("--formats", nargs="+", default=["csv", "npz"], choices=["csv", "npz"])
    parser.add_argument("--pause", type=float, default=0.0,
                        help="seconds to sleep before each fit and each check")
    args = parser.parse_args()
    os.makedirs(args.dir, exist_ok=True)
    binaries = [("after", args.phongfit)] + ([("before", args.before)] if args.before else [])
    print("| binary | rows | format | wall s | fit.seconds | wall / fit | peak RSS MB | "
          "B/sample above start-up | start-up s | read + build s | solve s | rest s |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for size in args.sizes:
        n = int(float(size))
        files = {}
        for fmt in ("csv", "npz"):
            path = os.path.join(args.dir, f"samples-{size}.{fmt}")
            if not os.path.exists(path):
                subprocess.run([args.phongfit, "synth", "--scene", SCENE, "-m", MATERIAL, "-n",
                                str(n), "--noise", "0.01", "--seed", "1", "-o", path], check=True,
                               stderr=subprocess.DEVNULL)
            files[fmt] = path
        rows = sum(1 for _ in open(files["csv"])) - 1
        configs = [(name, binary, fmt, path) for name, binary in binaries
                   for fmt, path in files.items() if fmt in args.formats]
        runs = {c[:3]: {key: [] for key in ("wall", "fit", "rss", "start", "check", "base")}
                for c in configs}
        # Every configuration once a round, so that a change in the machine's load over the run
        # slows them alike.
        for _ in range(args.repeats):
            for name, binary, fmt, path in configs:
                time.sleep(args.pause)
                with tempfile.NamedTemporaryFile(suffix=".json") as out:
                    wall, rss = timed([binary, "fit", SCENE, "--samples", path, "-q", "-o",
                                       out.name])
                    seconds = json.load(open(out.name))["fit"]["seconds"]
                start, base = timed([binary, "--version"])
                time.sleep(args.pause)
                check, _ = timed([binary, "check", SCENE, "--samples", path, "-q"])
                for key, value in (("wall", wall), ("fit", seconds), ("rss", rss),
                                   ("start", start), ("check", check), ("base", base)):
                    runs[(name, binary, fmt)][key].append(value)
        for name, binary, fmt, _ in configs:
            m = {key: statistics.median(values)
                 for key, values in runs[(name, binary, fmt)].items()}
            print(f"| {name} | {rows} | {fmt} | {m['wall']:.2f} | {m['fit']:.3f} | "
                  f"{m['wall'] / m['fit']:.1f} | {m['rss'] / 1024:.0f} | "
                  f"{(m['rss'] - m['base']) * 1024 / rows:.0f} | {m['start']:.2f} | "
                  f"{m['check'] - m['start']:.2f} | {m['fit']:.3f} | "
                  f"{m['wall'] - m['check'] - m['fit']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
