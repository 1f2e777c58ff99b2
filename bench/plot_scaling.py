#!/usr/bin/env python3
"""plot_scaling.py: log-log plot of wall time and time per iteration against N from scaling.csv.

Usage: bench/.venv/bin/python bench/plot_scaling.py bench/results/scaling.csv bench/results/scaling.svg

Reads the CSV that bench/run.sh writes (columns N, plan_median_s, plan_ms_per_iter,
baseline_median_s, baseline_ms_per_iter, ...) and draws plan and the bare-C baseline, with a
slope-1 guide (time linear in N) through plan's largest N.
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with open(sys.argv[1]) as f:
        rows = list(csv.DictReader(f))
    n = [int(r["N"]) for r in rows]
    col = lambda name: [float(r[name]) for r in rows]  # noqa: E731

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    ax = axes[0]
    ax.loglog(n, col("plan_median_s"), "o-", label="plan (whole process)")
    ax.loglog(n, col("baseline_median_s"), "s--", label="bare-C baseline (whole process)")
    ax.loglog(n, col("plan_solve_s"), "^:", label="plan: Ipopt solve only")
    guide = [col("plan_median_s")[-1] * x / n[-1] for x in n]
    ax.loglog(n, guide, color="grey", lw=0.8, label="slope 1 (linear in N)")
    ax.set_xlabel("N (steps, T = 5 s)")
    ax.set_ylabel("wall time, s (median)")
    ax.set_title("time vs N")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)

    ax = axes[1]
    ax.loglog(n, col("plan_ms_per_iter"), "o-", label="plan")
    ax.loglog(n, col("baseline_ms_per_iter"), "s--", label="bare-C baseline")
    guide = [col("plan_ms_per_iter")[-1] * x / n[-1] for x in n]
    ax.loglog(n, guide, color="grey", lw=0.8, label="slope 1")
    ax.set_xlabel("N (steps, T = 5 s)")
    ax.set_ylabel("ms per Ipopt iteration (whole process / iterations)")
    ax.set_title("time per iteration vs N")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)

    fig.tight_layout()
    fig.savefig(sys.argv[2])


if __name__ == "__main__":
    main()
