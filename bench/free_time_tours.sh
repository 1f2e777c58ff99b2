#!/usr/bin/env bash
# free_time_tours.sh: issue 22's side-by-side on free-time tours of 5, 15 and 50 waypoints (random
# walks of 1.5-4 m legs, 6 knots per leg, |a| <= 3, |v| <= 2.5 per axis, w_u = 0.1, w_s = 0.5,
# w_T = 1, goal.hard): plan against CasADi with the same formulation (bench/casadi_free_time.py)
# and the minimum-snap generator of the `minsnap-trajectories` pip package (bench/minsnap_tour.py),
# all in one run; each tour also as minimum time (w_u = w_s = 0: the fastest tour through the
# waypoints in order under the limits, what the min-snap row's slowed duration is to be set against). Needs target/release/plan and bench/.venv (bench/setup_venv.sh); makes
# bench/.venv-minsnap (pip install minsnap-trajectories==0.3.0) when it is missing.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
plan="${PLAN:-$root/target/release/plan}"
casadi_py="${CASADI_PY:-$here/.venv/bin/python}"
minsnap_py="$here/.venv-minsnap/bin/python"
if [ ! -x "$minsnap_py" ]; then
    python3 -m venv "$here/.venv-minsnap"
    "$minsnap_py" -m pip install -q minsnap-trajectories==0.3.0
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
echo "| waypoints | weights | N | plan: solve ms | plan: duration s | plan: limits held | CasADi: solve ms | CasADi: duration s | plan − CasADi cost | min-snap: generate ms | min-snap: duration at its allocation s (max \|v\|, \|a\|) | min-snap: duration slowed to hold the limits s |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for k in 5 15 50; do
  for variant in effort minimum-time; do
    c="$work/tour$k.toml"
    "$casadi_py" "$here/casadi_free_time.py" --tour "$k" --seed 1 --write-config "$c" > /dev/null 2>&1
    if [ "$variant" = minimum-time ]; then
        sed -i -e 's/^control = 0.1$/control = 0.0/' -e 's/^smoothness = 0.5$/smoothness = 0.0/' "$c"
    fi
    "$casadi_py" "$here/casadi_free_time.py" "$c" 2>/dev/null | tail -1 > "$work/casadi$k.json"
    "$plan" --config "$c" --out "$work/plan$k.csv" --summary "$work/plan$k.json" -q
    "$minsnap_py" "$here/minsnap_tour.py" "$c" > "$work/minsnap$k.json"
    python3 - "$k" "$work" "$variant" <<'PY'
import json, sys
k, w, variant = sys.argv[1], sys.argv[2], sys.argv[3]
p = json.load(open(f"{w}/plan{k}.json"))
c = json.load(open(f"{w}/casadi{k}.json"))
m = json.load(open(f"{w}/minsnap{k}.json"))
held = all(l["held"] for l in p["limits"].values())
weights = "w_u 0.1, w_s 0.5, w_T 1" if variant == "effort" else "w_T 1 only (minimum time)"
print(f"| {k} | {weights} | {p['steps']} | {p['timing']['solve_seconds'] * 1e3:.1f} | {p['duration']:.4f} | {held} "
      f"| {c['solve_seconds'] * 1e3:.1f} | {c['duration']:.4f} | {p['cost'] - c['cost']:+.1e} "
      f"| {m['generate_seconds'] * 1e3:.1f} | {m['duration_allocated']:.4f} ({m['max_abs_velocity']:.2f}, {m['max_abs_accel']:.2f}) "
      f"| {m['duration_within_limits']:.4f} |")
PY
  done
done
