#!/usr/bin/env bash
# bench/forest_routes.sh: the 2D "global" route search on random forests of 0.4 m boxes (issue 23):
# N boxes uniform in a square of side 30·sqrt(N/300) m, start (0, 0), goal at the far corner,
# solver.max_iter = 0 (the route search and one Ipopt call), and the pocket fixture where the
# class search stops at its limit of work. Prints wall time, routes found and route_search.
# Usage: bash bench/forest_routes.sh [BINARY] [N ...]   (default: this build; 300 1000 3000)
set -euo pipefail
cd "$(dirname "$0")/.."
binary="${1:-target/release/plan}"
shift || true
sizes=("${@:-300 1000 3000}")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for n in ${sizes[*]}; do
  python3 - "$tmp/forest$n.toml" "$n" <<'PY'
import random, sys
path, n = sys.argv[1], int(sys.argv[2])
random.seed(1)
side = 30 * (n / 300) ** 0.5
s = (f"[horizon]\nsteps = 40\ndt = 0.25\n[start]\nposition = [0.0, 0.0]\n[goal]\nposition = [{side}, {side}]\n"
     "[limits]\nmax_accel = 30.0\n[weights]\ncontrol = 0.1\nsmoothness = 0.5\nterminal = 600.0\nobstacle = 500.0\n"
     "[penalty]\nalpha = 20.0\n[initial_guess]\nstrategy = \"global\"\n[solver]\nmax_iter = 0\n")
for _ in range(n):
    x, y = random.uniform(1, side - 1), random.uniform(1, side - 1)
    s += f"[[obstacles]]\nmin = [{x:.3f}, {y:.3f}]\nmax = [{x + 0.4:.3f}, {y + 0.4:.3f}]\n"
open(path, "w").write(s)
PY
done
for scene in $(for n in ${sizes[*]}; do echo "$tmp/forest$n.toml"; done) tests/fixtures/global/pocket.toml; do
  start=$(date +%s.%N)
  "$binary" --config "$scene" -q --out "$tmp/o.csv" --summary "$tmp/s.json" >/dev/null 2>&1 || true
  end=$(date +%s.%N)
  python3 - "$tmp/s.json" "$(basename "$scene")" "$start" "$end" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]}: {float(sys.argv[4]) - float(sys.argv[3]):.2f} s wall, {len(s.get('routes', []))} routes, "
      f"route_search {json.dumps(s['route_search'])}")
PY
done
