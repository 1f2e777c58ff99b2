#!/usr/bin/env bash
# bench/sweep_first_point.sh [ROUNDS] [PLAN...]: how long shard 0/64 of a 10⁶-point spec takes
# from its start to its first solved point (the first record in shards/0.journal), for each plan
# binary given (default target/release/plan), interleaved round by round. Each run is stopped
# with SIGINT once its first point is recorded. Prints one line per run and the median per binary.
#
#   bash bench/sweep_first_point.sh 3 target/release/plan /tmp/plan-before
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
rounds=${1:-3}
shift || true
[ $# -gt 0 ] || set -- "$repo/target/release/plan"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat >"$work/spec.toml" <<EOF
# 10^6 points: the seed problem with a random obstacle weight
config = "$repo/configs/default.toml"
[random]
count = 1000000
seed = 1
"weights.obstacle" = { uniform = [100, 500] }
EOF
now() { date +%s.%N; }
declare -A times
for round in $(seq "$rounds"); do
    for plan in "$@"; do
        dir="$work/out-$round-$(basename "$plan")"
        start=$(now)
        "$plan" sweep "$work/spec.toml" --out-dir "$dir" --shard 0/64 --jobs 1 -q &
        pid=$!
        while :; do
            if [ -f "$dir/shards/0.journal" ] && [ "$(wc -l <"$dir/shards/0.journal")" -ge 2 ]; then
                break
            fi
            kill -0 "$pid" 2>/dev/null || { echo "$plan ended before its first point" >&2; exit 1; }
            sleep 0.01
        done
        seconds=$(awk "BEGIN{printf \"%.2f\", $(now) - $start}")
        kill -INT "$pid"
        wait "$pid" || true
        echo "round $round: $plan: first point solved after $seconds s"
        times[$plan]="${times[$plan]:-} $seconds"
    done
done
for plan in "$@"; do
    median=$(echo "${times[$plan]}" | tr ' ' '\n' | grep . | sort -n | awk '{a[NR]=$1} END{print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}')
    echo "$plan: median $median s over $rounds rounds (load $(cut -d' ' -f1-3 /proc/loadavg))"
done
