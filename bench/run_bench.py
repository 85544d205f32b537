#!/usr/bin/env python3
"""Runs fit_bench over sizes and configurations (a process each, so that peak memory is the
configuration's own), and scipy.optimize.least_squares ('lm', 'trf', analytic Jacobian) on the
same data from the same start. Writes results/fit_bench.csv, results/scipy.csv and
results/time_vs_error.png, and prints a table. Medians of --repeat runs.

  python3 bench/run_bench.py --build build [--sizes 1e3,1e4,1e5,1e6] [--big 1e7] [--repeat 3]
"""
import argparse
import csv
import io
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def run_fit_bench(binary, config, n, export=None):
    cmd = [binary, "--config", config, "--n", str(n), "--header"]
    if export:
        cmd += ["--export", export]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return next(csv.DictReader(io.StringIO(out)))


def max_error(row):
    return max(abs(float(v)) for k, v in row.items() if k.startswith("err_"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--sizes", default="1e3,1e4,1e5,1e6")
    ap.add_argument("--big", default="1e7", help="sizes run for 'streaming' only (empty: none)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scipy-max", type=float, default=1e6)
    ap.add_argument("--autodiff-max", type=float, default=1e6)
    args = ap.parse_args()
    binary = os.path.join(args.build, "bench", "fit_bench")
    results = os.path.join(HERE, "results")
    os.makedirs(results, exist_ok=True)
    sizes = [float(s) for s in args.sizes.split(",") if s]
    big = [float(s) for s in args.big.split(",") if s]

    rows = []
    scipy_rows = []
    for n in sizes + big:
        configs = (["streaming", "streaming-user-gauge"] if n in big else
                   ["streaming", "streaming-1t", "streaming-fast", "streaming-user-gauge"])
        if n <= args.autodiff_max and n not in big:
            configs.append("autodiff")
        for config in configs:
            runs = [run_fit_bench(binary, config, n) for _ in range(args.repeat if n not in big else 1)]
            med = {k: runs[0][k] for k in runs[0]}
            for key in ("solve_s", "total_s", "peak_mb"):
                med[key] = statistics.median(float(r[key]) for r in runs)
            med["max_rel_error"] = max_error(runs[0])
            med["runs"] = len(runs)
            rows.append(med)
            print(f"{config:15s} n={n:9.0f} solve {med['solve_s']:8.3f} s  peak {med['peak_mb']:7.1f} MB"
                  f"  iterations {med['iterations']:>3}  max rel. error {med['max_rel_error']:.2e}",
                  flush=True)
        if n <= args.scipy_max and n not in big:
            with tempfile.TemporaryDirectory() as tmp:
                data = os.path.join(tmp, "data.bin")
                ours = run_fit_bench(binary, "streaming", n, export=data)
                for method in ("lm", "trf"):
                    times, result = [], None
                    for _ in range(args.repeat):
                        out = subprocess.run([sys.executable, os.path.join(HERE, "scipy_fit.py"),
                                              data, method], check=True, capture_output=True,
                                             text=True).stdout
                        result = json.loads(out)
                        times.append(result["seconds"])
                    ours_cost = float(ours["cost"])
                    scipy_rows.append({
                        "n": int(n), "method": method, "scipy_s": statistics.median(times),
                        "phongfit_s": float(ours["solve_s"]),
                        "ratio": statistics.median(times) / float(ours["solve_s"]),
                        "scipy_cost": result["cost"], "phongfit_cost": ours_cost,
                        "relative_cost_difference": (result["cost"] - ours_cost) / ours_cost,
                        "nfev": result["nfev"]})
                    r = scipy_rows[-1]
                    print(f"scipy-{method:9s} n={n:9.0f} solve {r['scipy_s']:8.3f} s  "
                          f"(phongfit {r['phongfit_s']:.3f} s, ratio {r['ratio']:.1f}×)  "
                          f"cost difference {r['relative_cost_difference']:+.2e}", flush=True)

    solve = {float(r["n"]): float(r["solve_s"]) for r in rows if r["config"] == "streaming"}
    for n in big:
        if n in solve and 1e6 in solve:
            print(f"t({n:.0e}) / t(1e6) = {solve[n] / solve[1e6]:.1f}  (streaming, solve seconds)")

    with open(os.path.join(results, "fit_bench.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        writer.writeheader()
        writer.writerows(rows)
    if scipy_rows:
        with open(os.path.join(results, "scipy.csv"), "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(scipy_rows[0].keys()))
            writer.writeheader()
            writer.writerows(scipy_rows)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for config in sorted({r["config"] for r in rows}):
        pts = sorted((float(r["solve_s"]), r["max_rel_error"], float(r["n"])) for r in rows
                     if r["config"] == config)
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", label=config)
        for t, e, n in pts:
            ax.annotate(f"{n:.0e}", (t, e), fontsize=7, xytext=(3, 3), textcoords="offset points")
    for method in ("lm", "trf"):
        pts = sorted((r["scipy_s"], r["n"]) for r in scipy_rows if r["method"] == method)
        if pts:
            errs = [next(x["max_rel_error"] for x in rows
                         if x["config"] == "streaming" and float(x["n"]) == n) for _, n in pts]
            ax.loglog([p[0] for p in pts], errs, "s--", label=f"scipy {method} (same minimum)")
    ax.set_xlabel("solve time [s] (median)")
    ax.set_ylabel("largest relative parameter error vs truth")
    ax.set_title("phongfit: time against error (labels: samples)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(results, "time_vs_error.png"), dpi=110)


if __name__ == "__main__":
    main()
