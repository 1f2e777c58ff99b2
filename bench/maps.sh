#!/usr/bin/env bash
# bench/maps.sh: whole runs with many boxes far from the path and with maps (issue 23), this build
# against another (OLD, e.g. the previous main's target/release/plan), runs interleaved
# (new, old, new, old, ...) so that the machine's load falls on both alike; prints medians of the
# wall time, the CPU time (user + sys of the process) and the summary's solve_seconds, and whether
# the trajectory is byte-identical to the seed config's (and then whether the summary is the
# seed's, less `config`, `problem_hash`, `timing` and `map`).
# Scenes (generated here):
#   seed        configs/default.toml (one obstacle)
#   far_10k     the seed + 9 999 boxes 0.5 m square, 100-298 m away ([[obstacles]] in the TOML)
#   map_100k    the seed + a ROS map (PGM + YAML) 100 m away whose 448 x 448 checkerboard of
#               0.1 m cells touching only at corners merges into 100 352 boxes
#   maze        an 8 m x 6 m maze of 0.1 m cells (tests/suite/maps.rs's), "global", N = 60, S = 4
# Usage: bash bench/maps.sh [OLD_BINARY] [RUNS]   (default: no comparison, 7 runs)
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
seed = open("configs/default.toml").read()
with open(f"{tmp}/far_10k.toml", "w") as f:
    f.write(seed + "\n")
    for i in range(9999):
        x, y = 100 + 2 * (i % 100), 100 + 2 * (i // 100)
        f.write(f"[[obstacles]]\nmin = [{x}.0, {y}.0]\nmax = [{x}.5, {y}.5]\n")
side = 448
pgm = bytearray(f"P5 {side} {side} 255\n".encode())
pgm.extend(0 if (n // side + n % side) % 2 == 0 else 254 for n in range(side * side))
open(f"{tmp}/board.pgm", "wb").write(pgm)
open(f"{tmp}/board.yaml", "w").write("image: board.pgm\nresolution: 0.1\norigin: [100.0, 100.0, 0.0]\n")
open(f"{tmp}/map_100k.toml", "w").write(seed + '\n[map]\nfile = "board.yaml"\n')
walls = [([0.0, 0.0], [8.0, 0.2]), ([0.0, 5.8], [8.0, 6.0]), ([0.0, 0.0], [0.2, 6.0]),
         ([7.8, 0.0], [8.0, 6.0]), ([2.5, 0.0], [2.8, 4.2]), ([5.2, 1.8], [5.5, 6.0])]
maze = bytearray(b"P5 80 60 255\n")
for r in range(60):
    for i in range(80):
        c = ((i + 0.5) * 0.1, (59 - r + 0.5) * 0.1)
        maze.append(0 if any(all(lo[a] < c[a] < hi[a] for a in range(2)) for lo, hi in walls) else 254)
open(f"{tmp}/maze.pgm", "wb").write(maze)
open(f"{tmp}/maze.yaml", "w").write("image: maze.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n")
open(f"{tmp}/maze.toml", "w").write(
    "[horizon]\nsteps = 60\ndt = 0.2\n[start]\nposition = [1.0, 1.0]\n[goal]\nposition = [7.0, 5.0]\n"
    "[limits]\nmax_accel = 3.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n"
    "[penalty]\nalpha = 40.0\nsamples_per_step = 4\n[initial_guess]\nstrategy = \"global\"\n"
    "[map]\nfile = \"maze.yaml\"\n")
PY
OLD="$old" RUNS="$runs" TMP="$tmp" python3 - <<'PY'
import json, os, statistics, subprocess, time
tmp, runs, old = os.environ["TMP"], int(os.environ["RUNS"]), os.environ["OLD"]
builds = [("new", "target/release/plan")] + ([("old", old)] if old else [])
seed_bytes = {}
seed_summary = {}
for scene in ["configs/default.toml", f"{tmp}/far_10k.toml", f"{tmp}/map_100k.toml", f"{tmp}/maze.toml"]:
    name = os.path.basename(scene).removesuffix(".toml")
    got = {b: {"wall": [], "cpu": [], "solve": []} for b, _ in builds}
    note = {}
    for _ in range(runs):
        for build, binary in builds:
            if build in note and note[build].startswith("refused"):
                continue
            out = f"{tmp}/{build}.csv"
            cmd = [binary, "--config", scene, "-q", "--out", out, "--summary", f"{tmp}/s.json"]
            start = time.perf_counter()
            p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            _, status, usage = os.wait4(p.pid, 0)
            wall = time.perf_counter() - start
            err = p.stderr.read().decode()
            if os.waitstatus_to_exitcode(status) == 2:
                note[build] = "refused: " + err.strip().split(": ")[-1][:80]
                continue
            s = json.load(open(f"{tmp}/s.json"))
            got[build]["wall"].append(wall)
            got[build]["cpu"].append(usage.ru_utime + usage.ru_stime)
            got[build]["solve"].append(s["timing"]["solve_seconds"])
            data = open(out, "rb").read()
            # The summary less what names the file, the map or the clock.
            plain = {k: v for k, v in s.items() if k not in ("config", "problem_hash", "timing", "map")}
            if name == "default":
                seed_bytes[build] = data
                seed_summary[build] = plain
            same = " (trajectory = the seed's, byte for byte)" if data == seed_bytes.get(build) and name != "default" else ""
            if same:
                differ = sorted(k for k in set(plain) | set(seed_summary[build]) if plain.get(k) != seed_summary[build].get(k))
                same += "; summary = the seed's" if not differ else f"; summary differs in {', '.join(differ)}"
            boxes = f", {s['map']['boxes']} map boxes" if "map" in s else ""
            note[build] = f"{s['status']}, path_clearance {s['path_clearance']:.6f}{boxes}{same}"
    for build, _ in builds:
        g = got[build]
        if not g["wall"]:
            print(f"{name} [{build}]: {note.get(build)}")
            continue
        med = lambda k: statistics.median(g[k])
        print(f"{name} [{build}]: wall {med('wall'):.3f} s, cpu {med('cpu'):.3f} s, solve {med('solve'):.4f} s; {note[build]}")
PY
