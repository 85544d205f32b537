#!/usr/bin/env python3
"""A fit from NumPy arrays against the solve's own time: phongfit.fit() end to end (the columns'
checks, the per-sample terms, the search and the solve, the result as a dict) beside the
result's fit.seconds (the search and the solve alone) and the library's BuildFitData of the same
columns timed alone (the per-sample terms, which `phongfit fit` computes outside fit.seconds
too), in one process, medians of --repeat runs. "rest" is the fit's time beyond those two (the
uncertainty, the checks, the result); "library (C++)" is the library's whole fit of the same
columns timed in C++ (FitScene and the result's JSON, as `phongfit fit` runs it once the samples
are read), and "way in" what phongfit.fit() costs beyond it: the module's own share.
The same fit from float32 columns (one conversion each) shows what a copy on the way in costs.

  PYTHONPATH=build/python /usr/bin/python3 bench/python_fit_bench.py [--n 1e6] [--repeat 5]

The data: bench_data.h's scene (one point light, ambient, a unit sphere seen from (0, 0, 5)) and
material, relative noise 1%, all 12 parameters free but the gauge.
"""
import argparse
import statistics
import time

import numpy as np

import phongfit
from phongfit import _phongfit

SCENE = {
    "ambient": [0.1, 0.1, 0.1],
    "lights": [{"position": [2, 3, 4, 1]}],
    "viewer": [0, 0, 5, 1],
    "geometry": {"sphere": {"center": [0, 0, 0], "radius": 1}},
}
MATERIAL = {
    "ka": [0.2, 0.15, 0.1], "kd": [0.6, 0.4, 0.3], "ks": [0.5, 0.5, 0.45], "shininess": 40.0,
    "attenuation": {"constant": 1.0, "linear": 0.1, "quadratic": 0.05},
}


def timed_fit(samples, threads):
    """(phongfit.fit() seconds, its fit.seconds, BuildFitData's seconds, the library's whole fit
    timed in C++, the result)."""
    start = time.perf_counter()
    result = phongfit.fit(SCENE, samples, threads=threads)
    wall = time.perf_counter() - start
    columns = phongfit._columns(samples)
    build, _ = _phongfit.time_build_fit_data(SCENE, columns, "blinn-phong")
    library = _phongfit.time_library_fit(SCENE, columns, "blinn-phong", threads)
    return wall, result["fit"]["seconds"], build, library, result


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=float, default=1e6)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=0)
    args = ap.parse_args()
    samples = phongfit.synth(SCENE, MATERIAL, int(args.n), noise=0.01, seed=1)
    as_float32 = {k: (v if k == "light" else v.astype(np.float32)) for k, v in samples.items()}
    rows = {"float64 (in place)": [], "float32 (converted)": []}
    timed_fit(samples, args.threads)  # warm: page in the columns and the code
    for _ in range(args.repeat):  # alternating, so that a change of load hits both alike
        rows["float64 (in place)"].append(timed_fit(samples, args.threads))
        rows["float32 (converted)"].append(timed_fit(as_float32, args.threads))
    n = len(samples["light"])
    print(f"{n} samples, {args.repeat} runs each, threads={args.threads}; medians (min-max)")
    print(f"{'input':20} {'phongfit.fit()':>21} {'fit.seconds':>21} {'ratio':>6} "
          f"{'BuildFitData':>13} {'rest':>8} {'library (C++)':>21} {'way in':>7}")
    for name, runs in rows.items():
        wall, solve, build, library = ([r[k] for r in runs] for k in range(4))
        ratio = statistics.median(w / s for w, s in zip(wall, solve))
        rest = statistics.median(w - s - b for w, s, b in zip(wall, solve, build))
        # What calling from Python adds to the library's own fit of the same columns.
        way_in = statistics.median(w / l - 1.0 for w, l in zip(wall, library))

        def cell(values):
            return f"{statistics.median(values):.4f} s ({min(values):.3f}-{max(values):.3f})"

        print(f"{name:20} {cell(wall):>21} {cell(solve):>21} {ratio:6.3f} "
              f"{statistics.median(build) * 1e3:10.1f} ms {rest * 1e3:5.1f} ms "
              f"{cell(library):>21} {way_in * 100:+6.1f}%")
    result = rows["float64 (in place)"][-1][4]
    print(f"iterations {result['fit']['iterations']}, usable {result['fit']['usable']}, "
          f"shininess {result['shininess']:.6g}")


if __name__ == "__main__":
    main()
