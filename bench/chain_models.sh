#!/usr/bin/env bash
# bench/chain_models.sh [PLAN]: solve times of model.input = "acceleration", "jerk" and "snap"
# side by side on the seed scene at N = 20 (configs/default.toml) and N = 2000
# (bench/configs/n2000.toml), in one run: per cell the median wall time of REPEAT runs of the
# whole binary (hyperfine is not installed here), the Ipopt iterations and the status from the
# summary. Issue 21's BENCHMARKS.md table. With MAX_SPEED=s every run gets
# `--set limits.max_speed=s` (the knot rows, and with jerk or snap the Bézier rows between them)
# and a last column, the fraction of the limit the exact path reaches.
set -euo pipefail
plan=${1:-target/release/plan}
repeat=${REPEAT:-5}
limit=()
if [ -n "${MAX_SPEED:-}" ]; then
    limit=(--set "limits.max_speed=$MAX_SPEED")
fi
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '%-28s %-13s %10s %6s %s\n' config input median_s iters status
for cfg in configs/default.toml bench/configs/n2000.toml; do
    for input in acceleration jerk snap; do
        times=()
        for _ in $(seq "$repeat"); do
            start=$(date +%s.%N)
            "$plan" --config "$cfg" --set "model.input=\"$input\"" "${limit[@]}" -q --out "$work/t.csv" --summary "$work/s.json" || true
            end=$(date +%s.%N)
            times+=("$(python3 -c "print($end - $start)")")
        done
        median=$(printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
        read -r iters status speed < <(python3 -c "import json; s = json.load(open('$work/s.json')); \
print(s['iterations'], s['status'], s['limits'].get('max_speed', {}).get('fraction', ''))")
        printf '%-28s %-13s %10.3f %6s %s %s\n' "$cfg" "$input" "$median" "$iters" "$status" "$speed"
    done
done
