"""peer_maps.py: plan against fastpathplanning (Marcucci et al., "Fast path planning through large
collections of safe boxes", the PyPI package) on the same map scenes, in one run (issue 23 point 5).

Scenes, generated here (the maze and the 3D forest are tests/suite/maps.rs's):
  maze       a 12 m x 9 m serpentine of four inner walls, 0.1 m cells: plan reads it as a ROS
             map_server PGM + YAML; body radius 0.15 m
  forest2d   480 trunks of 2 x 2 cells on a jittered lattice, 26 m x 22 m, PGM + YAML; radius 0.1 m
  forest3d   8 trunks 0.3 m square and 3 m high as a binary PLY point cloud, 0.1 m voxels; radius 0.1 m
Both planners get the same start, goal, total time (plan: steps * dt) and zero velocity at both
ends. fastpathplanning plans a point through a union of FREE boxes: the script grows the
occupied cells by the body's radius (as squares: conservative at the corners, where plan's round
body may pass closer) and decomposes the free space of a bounding region into boxes (greedy
maximal boxes on the grid of all box faces, disjoint by default, every free point covered).
One checker samples both trajectories (plan's dense --sample-dt CSV, fastpathplanning's Bezier
curves at the same rate) and measures the distance to the occupied cells themselves.
Usage: bench/.venv/bin/python bench/peer_maps.py PLAN_BINARY REPS [disjoint|overlap]
"""

import json
import os
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

CELL = 0.1
SAMPLE_DT = 0.005


def xorshift(seed):
    state = seed

    def nxt(n):
        nonlocal state
        mask = (1 << 64) - 1
        state ^= (state << 13) & mask
        state ^= state >> 7
        state ^= (state << 17) & mask
        return state % n

    return nxt


def maze_cells():
    walls = [((0.0, 0.0), (12.0, 0.2)), ((0.0, 8.8), (12.0, 9.0)), ((0.0, 0.0), (0.2, 9.0)),
             ((11.8, 0.0), (12.0, 9.0)), ((2.3, 0.0), (2.6, 7.4)), ((4.7, 1.6), (5.0, 9.0)),
             ((7.1, 0.0), (7.4, 7.4)), ((9.5, 1.6), (9.8, 9.0))]
    cells = []
    for j in range(90):
        for i in range(120):
            c = ((i + 0.5) * CELL, (j + 0.5) * CELL)
            if any(all(lo[a] < c[a] < hi[a] for a in range(2)) for lo, hi in walls):
                cells.append((i, j))
    return cells


def forest2d_cells():
    nxt = xorshift(0x2545F4914F6CDD1D)
    cells = []
    for gj in range(20):
        for gi in range(24):
            i, j = 10 + gi * 10 + nxt(6), 10 + gj * 10 + nxt(6)
            cells += [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)]
    return cells


def forest3d_voxels():
    trunks = [(30, -2), (49, 1), (52, -14), (70, 1), (40, 18), (63, -6), (82, 12), (22, 11)]
    return [(i, j, k) for i0, j0 in trunks for i in range(i0, i0 + 3) for j in range(j0, j0 + 3) for k in range(30)]


def write_grid(tmp, name, size, cells):
    w, h = size
    occ = set(cells)
    img = bytearray(f"P5 {w} {h} 255\n".encode())
    for r in range(h):
        for i in range(w):
            img.append(0 if (i, h - 1 - r) in occ else 254)
    open(f"{tmp}/{name}.pgm", "wb").write(img)
    open(f"{tmp}/{name}.yaml", "w").write(
        f"image: {name}.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def write_ply(tmp, name, voxels):
    pts = []
    for i, j, k in voxels:
        for dx, dy in [(-0.02, -0.02), (0.02, 0.01)]:
            pts.append(((i + 0.5) * CELL + dx, (j + 0.5) * CELL + dy, (k + 0.5) * CELL))
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\n"
            "property float x\nproperty float y\nproperty float z\nend_header\n").encode()
    open(f"{tmp}/{name}.ply", "wb").write(head + b"".join(struct.pack("<3f", *p) for p in pts))


def free_boxes(occupied, lo, hi, overlap):
    """Boxes (L, U) whose union is exactly the region [lo, hi] minus the union of the boxes
    `occupied`: greedy maximal boxes on the grid of every face coordinate, each grown through the
    cells no box covers yet (disjoint boxes touching at faces) or, with `overlap`, through every
    free cell (overlapping boxes: fewer, larger, many more pairwise intersections)."""
    d = len(lo)
    axes = []
    for a in range(d):
        c = {lo[a], hi[a]}
        for ol, oh in occupied:
            c.update(min(max(v, lo[a]), hi[a]) for v in (ol[a], oh[a]))
        axes.append(np.array(sorted(c)))
    shape = tuple(len(ax) - 1 for ax in axes)
    blocked = np.zeros(shape, dtype=bool)
    for ol, oh in occupied:
        sl = tuple(slice(np.searchsorted(axes[a], max(ol[a], lo[a])),
                         np.searchsorted(axes[a], min(oh[a], hi[a]))) for a in range(d))
        blocked[sl] = True
    covered = blocked.copy()
    L, U = [], []
    flat, cursor = covered.reshape(-1), 0  # a view: the cells in C order (the last axis fastest)
    while True:
        while cursor < flat.size and flat[cursor:cursor + 4096].all():
            cursor += 4096
        if cursor >= flat.size:
            break
        cursor += int(np.argmin(flat[cursor:cursor + 4096]))
        start = np.unravel_index(cursor, shape)
        lo_i, hi_i = list(start), [s + 1 for s in start]
        for a in range(d):  # grow along x, then y, then z, through free cells (covered or not)
            while hi_i[a] < shape[a]:
                sl = tuple(slice(hi_i[b], hi_i[b] + 1) if b == a else slice(lo_i[b], hi_i[b]) for b in range(d))
                if (blocked if overlap else covered)[sl].any():
                    break
                hi_i[a] += 1
        covered[tuple(slice(lo_i[a], hi_i[a]) for a in range(d))] = True
        L.append([axes[a][lo_i[a]] for a in range(d)])
        U.append([axes[a][hi_i[a]] for a in range(d)])
    return np.array(L), np.array(U)


def distance_to_cells(points, cells):
    """The smallest Euclidean distance from the points to the closed cubes of side CELL at `cells`."""
    c = np.array(cells, dtype=float) * CELL
    best = np.inf
    for chunk in np.array_split(points, max(1, len(points) // 200)):
        g = np.maximum(np.maximum(c[None, :, :] - chunk[:, None, :], chunk[:, None, :] - (c[None, :, :] + CELL)), 0.0)
        best = min(best, float(np.sqrt((g * g).sum(axis=2)).min()))
    return best


def judge(pos, acc, scene):
    """One checker for both planners: length, goal, clearance to the cells, peak acceleration."""
    length = float(np.linalg.norm(np.diff(pos, axis=0), axis=1).sum())
    miss = float(np.linalg.norm(pos[-1] - np.array(scene["goal"])))
    clearance = distance_to_cells(pos, scene["cells"]) - scene["radius"]
    peak = float(np.abs(acc).max())
    ok = miss <= 0.05 and clearance >= -1e-6
    return {"length": length, "miss": miss, "clearance": clearance, "peak_accel": peak, "success": ok}


def main():
    binary, reps = sys.argv[1], int(sys.argv[2])
    overlap = len(sys.argv) > 3 and sys.argv[3] == "overlap"
    import fastpathplanning as fpp

    tmp = tempfile.mkdtemp(prefix="peer_maps.")
    try:
        run(binary, reps, overlap, tmp, fpp)
    finally:
        shutil.rmtree(tmp)


def run(binary, reps, overlap, tmp, fpp):
    common = "[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n"
    scenes = []
    cells = maze_cells()
    write_grid(tmp, "maze", (120, 90), cells)
    scenes.append(dict(name="maze", cells=cells, radius=0.15, start=[1.2, 1.0], goal=[10.8, 8.0], steps=100, dt=0.2,
                       accel=3.0, region=([0.0, 0.0], [12.0, 9.0]),
                       toml="[penalty]\nalpha = 50.0\nsamples_per_step = 4\n[map]\nfile = \"maze.yaml\"\n"))
    cells = forest2d_cells()
    write_grid(tmp, "forest2d", (260, 220), cells)
    scenes.append(dict(name="forest2d", cells=cells, radius=0.1, start=[0.5, 0.5], goal=[25.5, 21.5], steps=80, dt=0.2,
                       accel=4.0, region=([0.0, 0.0], [26.0, 22.0]),
                       toml="[penalty]\nalpha = 60.0\nsamples_per_step = 4\n[map]\nfile = \"forest2d.yaml\"\n"))
    cells = forest3d_voxels()
    write_ply(tmp, "forest3d", cells)
    scenes.append(dict(name="forest3d", cells=cells, radius=0.1, start=[0.0, 0.0, 1.0], goal=[10.0, 0.5, 1.5], steps=40,
                       dt=0.25, accel=3.0, region=([-2.0, -4.0, -1.0], [12.0, 4.0, 4.0]),
                       toml="[penalty]\nalpha = 50.0\nsamples_per_step = 4\n[map]\nfile = \"forest3d.ply\"\nresolution = 0.1\n"))
    rows = []
    for sc in scenes:
        d = len(sc["start"])
        accel = sc["accel"] if d == 2 else [3.0, 3.0, 2.0]
        cfg = (f"[horizon]\nsteps = {sc['steps']}\ndt = {sc['dt']}\n[start]\nposition = {sc['start']}\n"
               f"[goal]\nposition = {sc['goal']}\n[limits]\nmax_accel = {accel}\n{common}"
               f"[initial_guess]\nstrategy = \"global\"\n[vehicle]\nradius = {sc['radius']}\n{sc['toml']}")
        open(f"{tmp}/{sc['name']}.toml", "w").write(cfg)
        limit = np.array(accel if d == 3 else [accel] * 2)
        horizon = sc["steps"] * sc["dt"]
        # plan: the whole process (reading the map, merging the cells, route search, solve).
        walls, summary = [], None
        for _ in range(reps):
            t0 = time.perf_counter()
            p = subprocess.run([binary, "--config", f"{tmp}/{sc['name']}.toml", "-q", "--sample-dt", str(SAMPLE_DT),
                                "--out", f"{tmp}/p.csv", "--summary", f"{tmp}/p.json"], capture_output=True, text=True)
            walls.append(time.perf_counter() - t0)
            summary = json.load(open(f"{tmp}/p.json"))
        data = np.genfromtxt(f"{tmp}/p.csv", delimiter=",", skip_header=1)  # the last row has no control
        pos, acc = data[:, 2:2 + d], data[:-1, 2 + 2 * d:2 + 3 * d]
        r = judge(pos, acc, sc)
        r.update(scene=sc["name"], planner="plan", wall=statistics.median(walls), exit=p.returncode,
                 cost=summary["cost"], own_clearance=summary["path_clearance"], boxes=summary["map"]["boxes"],
                 limit_ok=bool(np.all(np.abs(acc) <= limit + 1e-6)), status=summary["status"],
                 collision_free=summary["collision_free"], warnings=summary["warnings"],
                 stderr=p.stderr.strip()[-300:], solve=summary["timing"].get("solve_seconds"))
        rows.append(r)
        # fastpathplanning: the free boxes (made by this script, timed apart), then SafeSet + plan.
        t0 = time.perf_counter()
        grown = [(tuple(np.array(c) * CELL - sc["radius"]), tuple((np.array(c) + 1) * CELL + sc["radius"]))
                 for c in sc["cells"]]
        L, U = free_boxes(grown, *sc["region"], overlap)
        decomp = time.perf_counter() - t0
        walls, prep, path, err = [], [], None, ""
        for _ in range(reps):
            t0 = time.perf_counter()
            try:
                with open(os.devnull, "w") as null:
                    old = sys.stdout
                    sys.stdout = null
                    try:
                        S = fpp.SafeSet(L, U, verbose=False)
                        prep.append(time.perf_counter() - t0)
                        path = fpp.plan(S, np.array(sc["start"], float), np.array(sc["goal"], float), horizon, [0.0, 1.0],
                                        der_init={1: np.zeros(d)}, der_term={1: np.zeros(d)}, verbose=False)
                    finally:
                        sys.stdout = old
            except Exception as e:  # a failure is a row of the table, not the end of the run
                err = f"{type(e).__name__}: {e}"[:120]
                path = None
            walls.append(time.perf_counter() - t0)
        r = {"scene": sc["name"], "planner": "fastpathplanning", "wall": statistics.median(walls), "decomp": decomp,
             "boxes": len(L), "error": err,
             "safeset": statistics.median(prep) if prep else None}
        if path is not None:
            ts = np.append(np.arange(0.0, path.duration - 1e-9, SAMPLE_DT), path.duration)
            pos = np.array([path(path.a + t) for t in ts])
            a2 = path.derivative().derivative()
            acc = np.array([a2(path.a + t) for t in ts])
            r.update(judge(pos, acc, sc))
            r["limit_ok"] = bool(np.all(np.abs(acc) <= limit + 1e-6))
            r["duration"] = path.duration
        rows.append(r)
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
