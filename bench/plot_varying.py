#!/usr/bin/env python3
"""How the per-pixel fit's time grows with pixels and views: the CSV of `varying_bench --grid
--csv FILE` as a log-log plot of seconds against samples, the uniform and the per-pixel fit of
each set side by side (one marker a set, one line per number of views).

    build/bench/varying_bench --grid --csv bench/results/varying_grid.csv
    python3 bench/plot_varying.py bench/results/varying_grid.csv docs/varying/time.png

Needs matplotlib (Debian: python3-matplotlib); nothing else in the project does.
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: plot_varying.py GRID.csv OUT.png")
    with open(sys.argv[1], newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"{sys.argv[1]}: no rows")
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for views in sorted({int(r["views"]) for r in rows}):
        sets = sorted((r for r in rows if int(r["views"]) == views), key=lambda r: int(r["samples"]))
        samples = [int(r["samples"]) for r in sets]
        line, = ax.plot(samples, [float(r["varying_s"]) for r in sets], "o-",
                        label=f"per-pixel kd, {views} views")
        ax.plot(samples, [float(r["uniform_s"]) for r in sets], "s--", color=line.get_color(),
                alpha=0.6, label=f"one material, {views} views")
        for r in sets:
            side = int(r["pixels_side"])
            ax.annotate(f"{side}²", (int(r["samples"]), float(r["varying_s"])), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("samples (pixels × views lit)")
    ax.set_ylabel("seconds (median)")
    ax.set_title("fit time against samples: per-pixel kd and one material")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)


if __name__ == "__main__":
    main()
