#!/usr/bin/env python3
"""callgrind_share.py: the share of instructions spent in the NLP callbacks, from a callgrind run.

Usage: callgrind_share.py CALLGRIND.OUT [--callbacks REGEX] [--label L]

Runs `callgrind_annotate --inclusive=yes` on the file and sums the inclusive instruction counts
(Ir) of the callback entry points (default: plan's `plan::ipopt::eval_*`; for the bare-C
baseline pass --callbacks '^(eval_f|eval_grad_f|eval_g|eval_jac_g|eval_h)$'). Prints one CSV
line: label, total Ir, IpoptSolve Ir, callbacks Ir, callbacks % of IpoptSolve, callbacks % of
the process, dynamic loader (rtld dl_main) % of the process. The callbacks never call each other,
so their inclusive counts add up without double counting.
"""
import argparse
import re
import subprocess
import sys

LINE = re.compile(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.*?)\s*(\[[^\]]*\])?\s*$")


def function_name(location):
    # "file:function" or "???:function"; C++ names contain "::" but the file part never does.
    m = re.match(r"^(\?\?\?|[^:]*?):(.*)$", location)
    return m.group(2) if m else location


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--callbacks", default=r"^plan::ipopt::eval_(f|grad_f|g|jac_g|h)(::|$|<)")
    ap.add_argument("--label", default="")
    ap.add_argument("--header", action="store_true", help="print the CSV header first")
    args = ap.parse_args()

    out = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", args.file],
                         check=True, capture_output=True, text=True).stdout
    total = solve = loader = callbacks = 0
    found = []
    cb = re.compile(args.callbacks)
    for line in out.splitlines():
        m = LINE.match(line)
        if not m:
            continue
        ir = int(m.group(1).replace(",", ""))
        loc = m.group(2)
        if loc == "PROGRAM TOTALS":
            total = ir
            continue
        name = function_name(loc)
        if name == "IpoptSolve":
            solve = max(solve, ir)
        elif name == "dl_main":
            loader = max(loader, ir)
        elif cb.search(name):
            callbacks += ir
            found.append(name)
    if not total or not solve:
        sys.exit(f"callgrind_share: no PROGRAM TOTALS or IpoptSolve in {args.file}")
    if args.header:
        print("label,total_ir,ipoptsolve_ir,callbacks_ir,callbacks_pct_of_solve,callbacks_pct_of_process,loader_pct_of_process,callbacks")
    print(f"{args.label},{total},{solve},{callbacks},{100 * callbacks / solve:.3f},"
          f"{100 * callbacks / total:.3f},{100 * loader / total:.3f},{'|'.join(sorted(set(found)))}")


if __name__ == "__main__":
    main()
