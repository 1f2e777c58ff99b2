#!/usr/bin/env bash
# bench/union.sh: wall time of whole runs whose clearance is to a union of many boxes, this build
# against another (OLD, e.g. the previous main's target/release/plan), runs interleaved
# (new, old, new, old, ...) so that the machine's load falls on both alike; prints medians.
# Scenes: configs/default.toml (the seed config: one obstacle), a 2D 30 x 30 block of unit squares
# and a 3D 10 x 10 x 10 block of unit cubes, each crossed by a straight N = 200 path (obstacle
# weight 0, so the solve is short and the clearance is a large part of the run).
# Usage: bash bench/union.sh [OLD_BINARY] [RUNS]   (default: no comparison, 7 runs)
set -euo pipefail
cd "$(dirname "$0")/.."
old="${1:-}"
runs="${2:-7}"
cargo build --release -q
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 - "$tmp" <<'PY'
import sys
tmp = sys.argv[1]
head = """[horizon]
steps = 200
dt = {dt}
[start]
position = {start}
velocity = {v}
[goal]
position = {goal}
velocity = {v}
[limits]
max_accel = 3.0
[weights]
control = 0.1
smoothness = 0.5
terminal = 600.0
obstacle = 0.0
[initial_guess]
accel = {zero}
"""
with open(f"{tmp}/squares.toml", "w") as f:
    f.write(head.format(dt=0.2, start="[-2.0, 14.5]", goal="[38.0, 15.3]", v="[1.0, 0.0]", zero="[0.0, 0.0]"))
    for x in range(30):
        for y in range(30):
            f.write(f"[[obstacles]]\nmin = [{x}.0, {y}.0]\nmax = [{x + 1}.0, {y + 1}.0]\n")
with open(f"{tmp}/cubes.toml", "w") as f:
    f.write(head.format(dt=0.07, start="[-1.0, 5.0, 4.5]", goal="[13.0, 5.5, 5.0]", v="[1.0, 0.0, 0.0]", zero="[0.0, 0.0, 0.0]"))
    for x in range(10):
        for y in range(10):
            for z in range(10):
                f.write(f"[[obstacles]]\nmin = [{x}.0, {y}.0, {z}.0]\nmax = [{x + 1}.0, {y + 1}.0, {z + 1}.0]\n")
PY
OLD="$old" RUNS="$runs" TMP="$tmp" python3 - <<'PY'
import json, os, statistics, subprocess, time
tmp, runs, old = os.environ["TMP"], int(os.environ["RUNS"]), os.environ["OLD"]
builds = [("new", "target/release/plan")] + ([("old", old)] if old else [])
for scene in ["configs/default.toml", f"{tmp}/squares.toml", f"{tmp}/cubes.toml"]:
    times = {name: [] for name, _ in builds}
    clearance = {}
    for _ in range(runs):
        for name, binary in builds:
            if times[name] == ["timeout"]:
                continue
            cmd = [binary, "--config", scene, "-q", "--out", f"{tmp}/o.csv", "--summary", f"{tmp}/s.json"]
            start = time.perf_counter()
            try:
                subprocess.run(cmd, timeout=60, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            except subprocess.TimeoutExpired:
                times[name] = ["timeout"]
                continue
            times[name].append(time.perf_counter() - start)
            clearance[name] = json.load(open(f"{tmp}/s.json"))["path_clearance"]
    row = []
    for name, _ in builds:
        t = times[name]
        row.append(f"{name} " + ("did not finish in 60 s" if t == ["timeout"] else f"{statistics.median(t):.3f} s (path_clearance {clearance[name]})"))
    print(f"{os.path.basename(scene)}: " + ", ".join(row))
PY
