#!/usr/bin/env bash
# bench/global.sh: wall time of initial_guess.strategy = "global" against "multi-start" and one
# solve ("bang-bang"), each with --jobs 1 and 2, side by side in one hyperfine run per scene
# (medians). Release build. Writes bench/results/global_<scene>.{json,md} and prints the table.
# Usage: bash bench/global.sh [RUNS]   (default 5 runs after 1 warm-up)
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-5}"
cargo build --release -q
B=target/release/plan
out=bench/results
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for scene in tests/fixtures/global/random12.toml tests/fixtures/global/random20.toml configs/homotopy.toml; do
    name=$(basename "$scene" .toml)
    margin=(--set penalty.ensure_clearance=0.1)
    [ "$name" = homotopy ] && margin=()
    base="$B --config $scene ${margin[*]} -q --out $tmp/x.csv"
    hyperfine -N --warmup 1 --runs "$runs" --export-json "$out/global_$name.json" \
        --export-markdown "$out/global_$name.md" \
        -n "one solve" "$base --set initial_guess.strategy=\"bang-bang\"" \
        -n "multi-start --jobs 1" "$base --set initial_guess.strategy=\"multi-start\" --jobs 1" \
        -n "multi-start --jobs 2" "$base --set initial_guess.strategy=\"multi-start\" --jobs 2" \
        -n "global --jobs 1" "$base --set initial_guess.strategy=\"global\" --jobs 1" \
        -n "global --jobs 2" "$base --set initial_guess.strategy=\"global\" --jobs 2" >/dev/null
    python3 - "$out/global_$name.json" "$name" <<'PY'
import json, sys
rows = json.load(open(sys.argv[1]))["results"]
med = {r["command"]: r["median"] for r in rows}
one = med["one solve"]
print(f"{sys.argv[2]}: " + ", ".join(f"{k} {v:.3f} s ({v / one:.1f}x one solve)" for k, v in med.items()))
print(f"  global/multi-start (jobs 1) {med['global --jobs 1'] / med['multi-start --jobs 1']:.2f}, "
      f"jobs 2/jobs 1: global {med['global --jobs 2'] / med['global --jobs 1']:.2f}, "
      f"multi-start {med['multi-start --jobs 2'] / med['multi-start --jobs 1']:.2f}")
PY
done
