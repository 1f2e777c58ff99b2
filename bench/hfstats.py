#!/usr/bin/env python3
"""hfstats.py: pools the rounds of interleaved hyperfine runs and prints medians and ratios.

Usage: hfstats.py [--ref NAME] [--title T] [--json OUT.json] [--cpu] ROUND.json...

Each ROUND.json is one `hyperfine --export-json` file; commands are matched by their `-n` name
across rounds. For each command it prints the pooled median, min and interquartile range of every
timed run, the ratio of pooled medians to the reference command (`--ref`, default: the first
command), and the median of the per-round ratios (each round runs all commands back to back, so
the per-round ratio is the side-by-side one that survives slow drifts of the machine's load).
With --cpu the times are CPU times (user + system) instead of wall times: hyperfine 1.15
exports only their mean per command and round, so each round contributes one value per command.
CPU time is less sensitive than wall time to other processes on a loaded machine.
Standard library only (run with any python3).
"""
import argparse
import json
import statistics
import sys


def quartiles(xs):
    xs = sorted(xs)
    if len(xs) < 4:
        return xs[0], xs[-1]
    q = statistics.quantiles(xs, n=4, method="inclusive")
    return q[0], q[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", help="the command name ratios are taken against (default: first)")
    ap.add_argument("--title", default="")
    ap.add_argument("--json", help="write the table as JSON here too")
    ap.add_argument("--cpu", action="store_true", help="CPU time (user + system means) instead of wall time")
    ap.add_argument("rounds", nargs="+")
    args = ap.parse_args()

    order, pooled, per_round = [], {}, []
    for path in args.rounds:
        with open(path) as f:
            results = json.load(f)["results"]
        medians = {}
        for r in results:
            name = r["command"]
            if name not in pooled:
                order.append(name)
                pooled[name] = []
            times = [r["user"] + r["system"]] if args.cpu else r["times"]
            pooled[name].extend(times)
            medians[name] = statistics.median(times)
        per_round.append(medians)

    ref = args.ref or order[0]
    if ref not in pooled:
        sys.exit(f"hfstats: no command named {ref!r} (have {order})")
    ref_median = statistics.median(pooled[ref])
    rows = []
    for name in order:
        t = pooled[name]
        med = statistics.median(t)
        q1, q3 = quartiles(t)
        paired = [m[name] / m[ref] for m in per_round if name in m and ref in m]
        rows.append({
            "command": name,
            "runs": len(t),
            "median_s": med,
            "min_s": min(t),
            "q1_s": q1,
            "q3_s": q3,
            "ratio_to_ref": med / ref_median,
            "paired_ratio_median": statistics.median(paired) if paired else None,
            "paired_ratio_min": min(paired) if paired else None,
            "paired_ratio_max": max(paired) if paired else None,
        })

    if args.title:
        what = ", CPU time (user + system)" if args.cpu else ""
        print(f"**{args.title}** (reference: `{ref}`, {len(args.rounds)} interleaved rounds{what})\n")
    print("| command | runs | median ms | min ms | IQR ms | median / ref | per-round ratio median [min, max] |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        paired = ("—" if r["paired_ratio_median"] is None else
                  f'{r["paired_ratio_median"]:.3f} [{r["paired_ratio_min"]:.3f}, {r["paired_ratio_max"]:.3f}]')
        print(f'| {r["command"]} | {r["runs"]} | {1e3 * r["median_s"]:.2f} | {1e3 * r["min_s"]:.2f} | '
              f'{1e3 * r["q1_s"]:.2f}–{1e3 * r["q3_s"]:.2f} | {r["ratio_to_ref"]:.3f} | {paired} |')
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"reference": ref, "rounds": len(args.rounds), "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
