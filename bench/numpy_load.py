#!/usr/bin/env python3
"""What NumPy takes to load a samples .npz, beside read_bench's figures for phongfit's reader:
np.load of every array (the zip member's CRC checked as it is read, as phongfit checks it), then
what phongfit also does to each row: the normal normalised and every value checked finite.
Medians over --repeats runs, wall seconds.

    /usr/bin/python3 bench/numpy_load.py build/bench-data/samples-1e6.npz [--repeats 15]

(Debian's python3-numpy, which .ci/setup installs, is for /usr/bin/python3.)
"""
import argparse
import statistics
import sys
import time

import numpy as np


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("npz")
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    load, check = [], []
    for _ in range(args.repeats):
        began = time.perf_counter()
        with np.load(args.npz) as archive:
            arrays = {name: archive[name] for name in archive.files}
        load.append(time.perf_counter() - began)
        began = time.perf_counter()
        length = np.sqrt(arrays["nx"] ** 2 + arrays["ny"] ** 2 + arrays["nz"] ** 2)
        _ = [arrays[c] / length for c in ("nx", "ny", "nz")]
        finite = all(np.isfinite(a).all() for a in arrays.values())
        check.append(time.perf_counter() - began)
        if not finite:
            sys.exit(f"{args.npz}: a value is not finite")
    rows = len(arrays["light"])
    print("| file | rows | np.load s | normalise + check s | both s |")
    print("|---|---:|---:|---:|---:|")
    print(f"| {args.npz} | {rows} | {statistics.median(load):.3f} | "
          f"{statistics.median(check):.3f} | "
          f"{statistics.median([a + b for a, b in zip(load, check)]):.3f} |")


if __name__ == "__main__":
    main()
