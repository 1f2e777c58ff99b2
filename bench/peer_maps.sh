#!/usr/bin/env bash
# bench/peer_maps.sh: plan against a peer that plans through boxes, the PyPI package
# fastpathplanning (Marcucci, Nobel, Tedrake, Boyd), on the maze and forest map scenes of issue 23,
# in one run, side by side: wall time (median of REPS), path length, success (goal reached and
# clear of the occupied cells, one checker for both), peak acceleration against plan's limit, and
# plan's cost and clearance. Scenes and checker: bench/peer_maps.py.
# Makes bench/.venv (if absent) and installs fastpathplanning into it (with cvxpy + Clarabel).
# Usage: bash bench/peer_maps.sh [REPS] [disjoint|overlap]   (default 3 disjoint: the free boxes
#        the peer gets; "overlap" grows them through each other, see bench/peer_maps.py)
set -euo pipefail
cd "$(dirname "$0")/.."
reps="${1:-3}"
boxes="${2:-disjoint}"
[ -x bench/.venv/bin/python ] || python3 -m venv bench/.venv
bench/.venv/bin/python -c 'import fastpathplanning' 2>/dev/null || bench/.venv/bin/pip install -q fastpathplanning
nice -n 10 cargo build --release -q
echo "free boxes for the peer: $boxes; load before: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores, $(date -u +%FT%TZ)"
bench/.venv/bin/pip show fastpathplanning cvxpy clarabel numpy 2>/dev/null | grep -E '^(Name|Version):' | paste - - | tr '\n' ';'
echo
echo "plan $(git rev-parse --short HEAD): $(target/release/plan --version 2>/dev/null || true)"
out=$(mktemp)
trap 'rm -f "$out"' EXIT
nice -n 10 bench/.venv/bin/python bench/peer_maps.py target/release/plan "$reps" "$boxes" >"$out"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$out" <<'PY'
import json, sys
rows = json.load(open(sys.argv[1]))
print("| scene | planner | boxes | wall (median) | path length | goal miss | clearance to the cells − radius | peak \\|a\\| (limit ok) | success | cost / notes |")
print("|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    if "length" not in r:
        print(f"| {r['scene']} | {r['planner']} | {r['boxes']} | {r['wall']:.2f} s | — | — | — | — | **failed** | {r.get('error')} |")
        continue
    if r["planner"] == "plan":
        note = (f"cost {r['cost']:.4f}, status {r['status']}, exit {r['exit']}, solve {r['solve']:.2f} s, "
                f"own path_clearance {r['own_clearance']:.4f}, collision_free {r['collision_free']}")
        if r["warnings"]:
            note += f", warnings: {'; '.join(str(w) for w in r['warnings'])[:200]}"
        boxes = f"{r['boxes']} occupied"
    else:
        note = f"free boxes made by the script in {r['decomp']:.2f} s (not in the wall); SafeSet {r['safeset']:.2f} s of the wall"
        boxes = f"{r['boxes']} free"
    print(f"| {r['scene']} | {r['planner']} | {boxes} | {r['wall']:.2f} s | {r['length']:.3f} m | {r['miss']:.1e} m | "
          f"{r['clearance']:.4f} m | {r['peak_accel']:.2f} ({'yes' if r['limit_ok'] else '**no**'}) | "
          f"{'yes' if r['success'] else '**no**'} | {note} |")
PY
