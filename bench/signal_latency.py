#!/usr/bin/env python3
"""How long SIGINT/SIGTERM takes to end a run of the N = 20 000 problem, at three moments.

Usage: bench/signal_latency.py [--tries 10] [--signal INT|TERM] LABEL=PLAN_BINARY [LABEL=PLAN_BINARY ...]

Each try runs every binary at every moment, interleaved (binary after binary, moment after
moment), so that the machine's load falls on all of them alike; the latency is the time from
kill(2) to the end of waitpid(2). Moments (release build, configs/default.toml with
horizon.steps = 20000, horizon.dt = 0.00025, --verbose so that Ipopt's iteration lines mark time):

  before-solve   the moment the run's temporary output file appears (inputs checked, outputs
                 staged; the solve starts next)
  factorization  0.4 s after that: Ipopt is in its first factorization (the first iteration
                 line appears ~1.2 s after the temporary file on an idle machine)
  iterations     0.3 s after Ipopt's iteration 2 line: mid-iteration

Every run must end with 128 + the signal's number, leave out.csv as it was and no temporary
file; the script stops with an error otherwise. Prints the median and the range per binary and
moment.
"""

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(REPO, "configs", "default.toml")
ARGS = ["--config", CONFIG, "--set", "horizon.steps=20000", "--set", "horizon.dt=0.00025",
        "--out", "out.csv", "--summary", "s.json", "-v"]
OLD = b"previous contents\n"
MOMENTS = ["before-solve", "factorization", "iterations"]


def one(binary, moment, signo):
    work = tempfile.mkdtemp(prefix="plan-signal-")
    try:
        with open(os.path.join(work, "out.csv"), "wb") as f:
            f.write(OLD)
        proc = subprocess.Popen([binary] + ARGS, cwd=work, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
        second = threading.Event()
        lines = []

        def read():
            for line in proc.stderr:
                lines.append(line)
                if line.lstrip().startswith(b"2 "):
                    second.set()
        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        if moment == "iterations":
            if not second.wait(120):
                raise SystemExit(f"{binary}: no iteration 2 within 120 s")
            time.sleep(0.3)
        else:
            deadline = time.monotonic() + 60
            while not any(n.startswith(".out.csv.") for n in os.listdir(work)):
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise SystemExit(f"{binary}: no temporary file within 60 s")
            if moment == "factorization":
                time.sleep(0.4)
        sent = time.monotonic()
        proc.send_signal(signo)
        code = proc.wait(timeout=120)
        latency = time.monotonic() - sent
        reader.join(5)
        left = sorted(os.listdir(work))
        with open(os.path.join(work, "out.csv"), "rb") as f:
            kept = f.read() == OLD
        if code != 128 + signo or not kept or left != ["out.csv"]:
            raise SystemExit(f"{binary} at {moment}: exit {code}, out.csv kept {kept}, files {left}\n"
                             + b"".join(lines[-5:]).decode(errors="replace"))
        return latency
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tries", type=int, default=10)
    ap.add_argument("--signal", choices=["INT", "TERM"], default="TERM")
    ap.add_argument("binaries", nargs="+", metavar="LABEL=PLAN_BINARY")
    a = ap.parse_args()
    signo = signal.SIGINT if a.signal == "INT" else signal.SIGTERM
    binaries = [b.split("=", 1) for b in a.binaries]
    got = {(label, m): [] for label, _ in binaries for m in MOMENTS}
    for t in range(a.tries):
        for moment in MOMENTS:
            for label, binary in binaries:
                got[(label, moment)].append(one(binary, moment, signo))
        print(f"try {t + 1}/{a.tries} done", file=sys.stderr)
    print(f"SIG{a.signal} latency, {a.tries} tries each (median, min-max), seconds:")
    for moment in MOMENTS:
        for label, _ in binaries:
            xs = got[(label, moment)]
            print(f"  {moment:14} {label:10} {statistics.median(xs):7.3f}  ({min(xs):.3f}-{max(xs):.3f})")


if __name__ == "__main__":
    main()
