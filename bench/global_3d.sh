#!/usr/bin/env bash
# bench/global_3d.sh: 3D initial_guess.strategy = "global" against "multi-start" on the same
# scene, interleaved run by run (medians of wall time and of user CPU time over RUNS rounds),
# and the route search's own time: global and one solve ("bang-bang") with solver.max_iter = 0,
# whose difference is the route search plus building its starts. Release build. With
# OLD=path/to/plan (a build of another commit) its runs are interleaved too.
# Usage: [OLD=...] bash bench/global_3d.sh [RUNS]   (default 5 rounds after 1 warm-up)
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-5}"
cargo build --release -q
python3 - "$runs" "${OLD:-}" <<'PY'
import os, resource, statistics, subprocess, sys, tempfile, time
runs, old = int(sys.argv[1]), sys.argv[2]
new = "target/release/plan"
scenes = ["tests/fixtures/global/wall_3d.toml", "tests/fixtures/global/thin_wall_3d.toml",
          "configs/window_3d.toml", "configs/pillar_3d.toml", "configs/climb_3d.toml"]
out = tempfile.mkdtemp()
def variants(binary, tag):
    s = lambda v: ["--set", f'initial_guess.strategy="{v}"']
    zero = ["--set", "solver.max_iter=0"]
    return [(f"{tag}multi-start", binary, s("multi-start")), (f"{tag}global", binary, s("global")),
            (f"{tag}global, max_iter 0", binary, s("global") + zero),
            (f"{tag}one solve, max_iter 0", binary, s("bang-bang") + zero)]
def run(binary, scene, extra):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([binary, "--config", scene, "-q", "--out", os.path.join(out, "x.csv"), *extra],
                   check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime - before.ru_utime
for scene in scenes:
    vs = variants(new, "") + (variants(old, "old ") if old else [])
    times = {name: [] for name, _, _ in vs}
    for r in range(runs + 1):
        order = vs if r % 2 == 0 else vs[::-1]
        for name, binary, extra in order:
            w, u = run(binary, scene, extra)
            if r > 0:
                times[name].append((w, u))
    med = {k: (statistics.median(w for w, _ in v), statistics.median(u for _, u in v)) for k, v in times.items()}
    print(f"{os.path.basename(scene)}:")
    for k, (w, u) in med.items():
        print(f"  {k:28s} {w:7.3f} s wall  {u:7.3f} s user")
    for tag in [""] + (["old "] if old else []):
        search = med[f"{tag}global, max_iter 0"][1] - med[f"{tag}one solve, max_iter 0"][1]
        g, m = med[f"{tag}global"][1], med[f"{tag}multi-start"][1]
        print(f"  {tag or 'new '}route search {search:.3f} s user; global {g:.3f} vs multi-start {m:.3f} + search "
              f"{m + search:.3f} (global/multi-start {g / m:.2f})")
PY
