#!/usr/bin/env python3
"""min_time.py: plan's minimum-time flights against exact time-optimal peers, side by side.

Usage: bench/.venv/bin/python bench/min_time.py [--plan target/release/plan] [--steps N ...]
       (bench/setup_venv.sh makes the venv; this script installs `ruckig` into it if missing)

For rest-to-rest moves in 2D and 3D (the table MOVES), plan solves the minimum-time problem
(issue 22): `horizon.free_time = true`, `weights.time = 1`, every other weight 0,
`goal.hard = true`, per-axis `limits.max_velocity` and `limits.max_accel`, and with
`model.input = "jerk"` also `limits.max_jerk`. Its `duration` (the summary) is compared with

- acceleration input: the closed-form bang-coast-bang time of the slowest axis,
  T_i = d/v + v/a when d >= v^2/a, else 2 sqrt(d/a) (written here, per axis);
- jerk input: ruckig's time-optimal, jerk-limited trajectory (the `ruckig` package, Berscheid &
  Kroeger 2021: exact, synchronised over the axes, so its duration is the slowest axis's
  time-optimal one, with the same velocity, acceleration and jerk limits).

Both peers are exact in continuous time; plan's controls are constant over each of its N
steps (of one allocated length h: a rest-to-rest move is one segment), so its optimum is never
below the peer's (that would break a limit: with jerk input the limits between the knots are
held through Bézier control points, which is sufficient, so conservative) and approaches it as
N grows. ruckig's synchronised duration is checked against its slowest axis alone (for a
rest-to-rest move every axis can be slowed to any longer time, so the two are equal). Printed:
one row per move and N with plan's duration, the peer's, the ratio, plan's wall time, whether
its summary says every limit held, and whether plan's duration is at or above the peer's to the
solver's tolerance (1e-6 relative). The exit code is 1 when any run fails, breaks a limit or
is below the peer. The tests (tests/suite/free_time.rs) check the closed forms (bang-coast-bang,
and the jerk-limited move that reaches its velocity limit) through the binary without Python.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# (name, start, goal, max_velocity, max_accel, max_jerk)
MOVES = [
    ("2d short", [0.0, 0.0], [0.6, -0.3], [2.0, 2.0], [2.0, 2.0], [10.0, 10.0]),
    ("2d long", [0.0, 0.0], [6.0, 2.0], [2.0, 1.5], [3.0, 2.0], [8.0, 8.0]),
    ("3d room", [0.5, 0.5, 0.3], [4.0, 3.2, 1.8], [1.5, 1.5, 1.0], [2.0, 2.0, 1.5], [6.0, 6.0, 6.0]),
    ("3d climb", [0.0, 0.0, 0.0], [1.0, -0.5, 2.5], [2.0, 2.0, 0.8], [2.5, 2.5, 1.0], [5.0, 5.0, 4.0]),
    # Jerk-bound moves (v·j < a² on an axis: the acceleration limit is never reached).
    ("2d soft jerk", [0.0, 0.0], [5.0, -3.0], [1.2, 1.0], [2.0, 2.0], [1.5, 2.5]),
    ("3d soft jerk", [1.0, 0.0, 0.5], [-3.0, 2.5, 2.0], [1.5, 1.0, 0.6], [1.0, 1.2, 1.5], [0.8, 2.0, 1.0]),
]


def ensure_ruckig():
    try:
        import ruckig  # noqa: F401
    except ImportError:
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "ruckig"], check=True)


def bang_coast_bang(d, v, a):
    """Rest-to-rest minimum time over distance d under |v| <= v, |a| <= a (one axis)."""
    d = abs(d)
    if d >= v * v / a:
        return d / v + v / a
    return 2.0 * math.sqrt(d / a)


def ruckig_time(start, goal, v, a, j):
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    n = len(start)
    inp = InputParameter(n)
    inp.current_position, inp.target_position = start, goal
    inp.current_velocity = inp.current_acceleration = [0.0] * n
    inp.target_velocity = inp.target_acceleration = [0.0] * n
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = v, a, j
    trajectory = Trajectory(n)
    result = Ruckig(n).calculate(inp, trajectory)
    if result not in (Result.Working, Result.Finished):
        raise RuntimeError(f"ruckig: {result}")
    return trajectory.duration


def slowest_axis(start, goal, v, a, j):
    """The largest of ruckig's single-axis time-optimal durations."""
    return max(ruckig_time([s], [g], [vi], [ai], [ji]) for s, g, vi, ai, ji in zip(start, goal, v, a, j))


def vec(v):
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def config(move, steps, model, guess_seconds):
    _, start, goal, v, a, j = move
    text = (
        f"[horizon]\nsteps = {steps}\ndt = {guess_seconds / steps!r}\nfree_time = true\n"
        + (f"[model]\ninput = \"{model}\"\n" if model != "acceleration" else "")
        + f"[start]\nposition = {vec(start)}\n[goal]\nposition = {vec(goal)}\nhard = true\n"
        f"[limits]\nmax_velocity = {vec(v)}\nmax_accel = {vec(a)}\n"
    )
    if model == "jerk":
        text += f"max_jerk = {vec(j)}\n"
    text += "[weights]\ncontrol = 0.0\nsmoothness = 0.0\nterminal = 0.0\nobstacle = 0.0\ntime = 1.0\n"
    text += "[solver]\nmax_iter = 3000\ntol = 1e-9\n"
    return text


def run_plan(plan, text, workdir):
    path = os.path.join(workdir, "move.toml")
    with open(path, "w") as f:
        f.write(text)
    summary = os.path.join(workdir, "s.json")
    if os.path.exists(summary):
        os.remove(summary)
    t0 = time.perf_counter()
    p = subprocess.run([plan, "--config", path, "--out", os.path.join(workdir, "t.csv"), "--summary", summary, "-q"],
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if not os.path.exists(summary):
        return None, wall, p.returncode, p.stderr.strip().splitlines()[-1:] or [""]
    with open(summary) as f:
        s = json.load(f)
    held = all(entry.get("held", True) for entry in s.get("limits", {}).values())
    return s, wall, p.returncode, held


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plan", default=os.path.join(ROOT, "target", "release", "plan"))
    ap.add_argument("--steps", type=int, nargs="+", default=[20, 40, 80])
    ap.add_argument("--models", nargs="+", default=["acceleration", "jerk"])
    args = ap.parse_args()
    ensure_ruckig()
    print("| move | input | N | plan duration (s) | peer | peer duration (s) | plan / peer | plan wall (s) | exit "
          "| limits held | plan ≥ peer |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    bad = 0
    with tempfile.TemporaryDirectory() as workdir:
        for move in MOVES:
            name, start, goal, v, a, j = move
            for model in args.models:
                if model == "acceleration":
                    peer = "bang-coast-bang"
                    best = max(bang_coast_bang(g - s, vi, ai) for s, g, vi, ai in zip(start, goal, v, a))
                else:
                    peer = "ruckig"
                    best = ruckig_time(start, goal, v, a, j)
                    axis = slowest_axis(start, goal, v, a, j)
                    if abs(best - axis) > 1e-9 * best:
                        print(f"{name}: ruckig's synchronised {best} s is not its slowest axis's {axis} s", file=sys.stderr)
                        bad += 1
                for steps in args.steps:
                    s, wall, code, held = run_plan(args.plan, config(move, steps, model, 1.5 * best), workdir)
                    if s is None:
                        print(f"| {name} | {model} | {steps} | failed: {held[0]} | {peer} | {best:.4f} | | {wall:.3f} "
                              f"| {code} | | |")
                        bad += 1
                        continue
                    duration = s.get("duration")
                    ratio = duration / best if duration else float("nan")
                    above = duration >= best * (1.0 - 1e-6)
                    bad += (code != 0) + (not held) + (not above)
                    print(f"| {name} | {model} | {steps} | {duration:.4f} | {peer} | {best:.4f} | {ratio:.4f} | "
                          f"{wall:.3f} | {code} | {held} | {above} |")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
