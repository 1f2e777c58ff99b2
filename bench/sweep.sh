#!/usr/bin/env bash
# sweep.sh: a 500-run parameter sweep with plan (weights.obstacle x goal.position), one process
# per run, either with GNU parallel or as a plain serial loop; then one CSV table of the
# JSON summaries (jq).
#
# Usage: bench/sweep.sh [--jobs J | --xargs J | --serial] [--out DIR] [--plan BIN] [--config FILE] [--runs N]
#   --jobs J     GNU parallel -jJ (default: nproc)
#   --xargs J    xargs -PJ instead of GNU parallel (less per-job overhead than parallel's perl)
#   --serial     a plain for loop, one run after the other
#   --out DIR    where the CSVs, summaries and table.csv go (default: a new temporary directory)
#   --plan BIN   the plan binary (default: target/release/plan)
#   --config F   the base config (default: configs/default.toml)
#   --runs N     the first N points of the 25 x 20 grid (default and at most 500)
# Prints one line: mode=... runs=... failed=... seconds=... runs_per_s=... table=DIR/table.csv
# (seconds covers the runs only, not the table). A run that fails (exit != 0) is counted and
# the sweep goes on.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

jobs="$(nproc)"
mode=parallel
out=""
plan="target/release/plan"
config="configs/default.toml"
runs=500
while [ $# -gt 0 ]; do
    case "$1" in
        --jobs) jobs="$2"; mode=parallel; shift 2 ;;
        --xargs) jobs="$2"; mode=xargs; shift 2 ;;
        --serial) mode=serial; shift ;;
        --out) out="$2"; shift 2 ;;
        --plan) plan="$2"; shift 2 ;;
        --config) config="$2"; shift 2 ;;
        --runs) runs="$2"; shift 2 ;;
        -h|--help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "sweep.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
for tool in jq $([ "$mode" = parallel ] && echo parallel); do
    command -v "$tool" >/dev/null || { echo "sweep.sh: needs $tool (apt-get install -y $tool)" >&2; exit 2; }
done
[ -x "$plan" ] || { echo "sweep.sh: no plan binary at $plan (cargo build --release)" >&2; exit 2; }
[ -n "$out" ] || out="$(mktemp -d /tmp/plan-sweep.XXXXXX)"
rm -rf "$out"
mkdir -p "$out/runs"

# The grid: 25 obstacle weights x 20 goal positions = 500 points, one "id weight gx gy" per line.
grid="$out/grid.txt"
i=0
for w in $(seq 50 50 1250); do
    for gx in 8 9 10 11 12; do
        for gy in 6 7 8 9; do
            [ "$i" -lt "$runs" ] && printf '%03d %s %s %s\n' "$i" "$w" "$gx" "$gy"
            i=$((i + 1))
        done
    done
done >"$grid"
n="$(wc -l <"$grid")"

one_run() { # id weight gx gy
    "$plan" --config "$config" --set "weights.obstacle=$2" --set "goal.position=[$3,$4]" -q \
        --out "$out/runs/$1.csv" --summary "$out/runs/$1.json" || echo "$1" >>"$out/failed.txt"
}

start=$(date +%s.%N)
if [ "$mode" = serial ]; then
    while read -r id w gx gy; do
        one_run "$id" "$w" "$gx" "$gy"
    done <"$grid"
elif [ "$mode" = xargs ]; then
    export -f one_run
    export plan config out
    xargs -P "$jobs" -L 1 bash -c 'one_run "$@"' one_run <"$grid"
else
    export -f one_run
    export plan config out
    SHELL="$(command -v bash)" parallel --will-cite -j"$jobs" --colsep ' ' one_run {1} {2} {3} {4} :::: "$grid"
fi
end=$(date +%s.%N)

failed=0
[ -f "$out/failed.txt" ] && failed="$(wc -l <"$out/failed.txt")"
{
    echo "weight,goal_x,goal_y,status,iterations,cost,terminal_position_error,path_clearance,solve_seconds"
    while read -r id w gx gy; do
        jq -r --arg w "$w" --arg gx "$gx" --arg gy "$gy" \
            '[$w, $gx, $gy, .status, .iterations, .cost, .terminal_position_error,
              (.path_clearance // .knot_clearance), .solve_seconds] | @csv' "$out/runs/$id.json"
    done <"$grid"
} >"$out/table.csv"

awk -v m="$mode" -v j="$jobs" -v n="$n" -v f="$failed" -v s="$start" -v e="$end" -v t="$out/table.csv" \
    'BEGIN { d = e - s; printf "mode=%s jobs=%s runs=%d failed=%d seconds=%.3f runs_per_s=%.2f table=%s\n",
             m, (m == "serial" ? 1 : j), n, f, d, n / d, t }'
