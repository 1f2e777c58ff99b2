#!/usr/bin/env bash
# bench/one_planner.sh OLD NEW: instruction counts (valgrind's callgrind: repeatable whatever the
# machine's load) of whole runs of two plan builds side by side on the 2D and 3D N = 20 and
# N = 2000 configs, with a byte comparison of their trajectories; then, for NEW, 3D "multi-start"
# against "global" and the route search's own share (global and bang-bang with solver.max_iter = 0:
# the search and one Ipopt call per start, against one call). Issue 19's BENCHMARKS.md section (xv).
set -euo pipefail
old=${1:?usage: bench/one_planner.sh OLD_PLAN NEW_PLAN}
new=${2:?usage: bench/one_planner.sh OLD_PLAN NEW_PLAN}
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
count() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 | awk '/Collected/ {print $4}'; }
for cfg in configs/default.toml bench/configs/n2000.toml configs/pillar_3d.toml bench/configs/pillar_3d_n2000.toml; do
    a=$(count "$old" --config "$cfg" -q --out "$work/old.csv")
    b=$(count "$new" --config "$cfg" -q --out "$work/new.csv")
    same=$(cmp -s "$work/old.csv" "$work/new.csv" && echo identical || echo DIFFERENT)
    echo "$cfg old $a new $b $(python3 -c "print(f'{$b/$a:.4f}x')") $same"
done
for cfg in configs/window_3d.toml configs/climb_3d.toml tests/fixtures/global/thin_wall_3d.toml tests/fixtures/global/wall_3d.toml; do
    m=$(count "$new" --config "$cfg" --set 'initial_guess.strategy="multi-start"' -q --out "$work/m.csv")
    g=$(count "$new" --config "$cfg" --set 'initial_guess.strategy="global"' -q --out "$work/g.csv")
    g0=$(count "$new" --config "$cfg" --set 'initial_guess.strategy="global"' --set solver.max_iter=0 -q --out "$work/x.csv" --write-failed)
    b0=$(count "$new" --config "$cfg" --set 'initial_guess.strategy="bang-bang"' --set solver.max_iter=0 -q --out "$work/x.csv" --write-failed)
    echo "$cfg multi-start $m global $g route-search $((g0 - b0))"
done
