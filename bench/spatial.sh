#!/usr/bin/env bash
# bench/spatial.sh: 3D (configs/pillar_3d.toml) against 2D (configs/default.toml) and each
# against the CasADi model (bench/casadi_ref.py), at N = 20 and N = 2000 (bench/configs/
# n2000.toml, pillar_3d_n2000.toml: the same 5 s at dt = 0.0025). Release build, copied so a
# concurrent build cannot swap it. Whole-process wall times by hyperfine in R interleaved rounds
# (each round runs every command, forward on odd rounds, backward on even ones), pooled by
# bench/hfstats.py with per-round ratios; then R runs of each program reporting its own solver
# time: plan's summary `solve_seconds` (`timing.solve_seconds` in 2D: the wall time of the Ipopt
# call) and CasADi's `ipopt_wall_s` (its Ipopt's t_wall_total), `solve_s` (opti.solve(), which
# also builds the solver's functions) and `total_s`. Writes bench/results/spatial/ (raw rounds, n20.md, n2000.md, solver.md,
# load.txt) and prints the tables: BENCHMARKS.md (xi).
# Usage: bash bench/spatial.sh [ROUNDS]   (default 3)
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-3}"
PY="${PY:-python3}"
cargo build --release -q
out=bench/results/spatial
mkdir -p "$out/raw"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
B="$tmp/plan"
cp target/release/plan "$B"
: >"$out/load.txt"
load() { echo "[$(date -u +%FT%TZ)] $1: $(uptime | sed 's/^ *//')" | tee -a "$out/load.txt" >&2; }

# compare NAME "label|runs|warmup|command"...: R rounds of hyperfine, then hfstats (ref: plan 3D)
compare() {
    local name="$1" r i idx
    shift
    local specs=("$@") n="$#"
    rm -f "$out/raw/$name".r*.json
    load "$name begin"
    for ((r = 1; r <= rounds; r++)); do
        local parts=()
        for ((i = 0; i < n; i++)); do
            if ((r % 2)); then idx=$i; else idx=$((n - 1 - i)); fi
            IFS='|' read -r label runs warm cmd <<<"${specs[$idx]}"
            hyperfine -N --style none --warmup "$warm" --runs "$runs" \
                --export-json "$tmp/$name.$r.$idx.json" -n "$label" "$cmd" >/dev/null
            parts+=("$tmp/$name.$r.$idx.json")
        done
        jq -s '{results: map(.results[])}' "${parts[@]}" >"$out/raw/$name.r$r.json"
    done
    load "$name end"
    python3 bench/hfstats.py --ref "plan 3D" --title "$name" "$out/raw/$name".r*.json | tee "$out/$name.md"
}

compare n20 \
    "plan 2D|10|3|$B --config configs/default.toml -q --out $tmp/a.csv" \
    "plan 3D|10|3|$B --config configs/pillar_3d.toml -q --out $tmp/b.csv" \
    "casadi 2D|5|1|$PY bench/casadi_ref.py configs/default.toml --out $tmp/c.csv" \
    "casadi 3D|5|1|$PY bench/casadi_ref.py configs/pillar_3d.toml --out $tmp/d.csv"
compare n2000 \
    "plan 2D|3|1|$B --config bench/configs/n2000.toml -q --out $tmp/a.csv" \
    "plan 3D|3|1|$B --config bench/configs/pillar_3d_n2000.toml -q --out $tmp/b.csv" \
    "casadi 2D|1|0|$PY bench/casadi_ref.py bench/configs/n2000.toml --out $tmp/c.csv" \
    "casadi 3D|1|0|$PY bench/casadi_ref.py bench/configs/pillar_3d_n2000.toml --out $tmp/d.csv"

# The programs' own solver times, R runs each, interleaved.
load "solver begin"
: >"$tmp/solver.jsonl"
for ((r = 1; r <= rounds; r++)); do
    for c in configs/default.toml configs/pillar_3d.toml bench/configs/n2000.toml bench/configs/pillar_3d_n2000.toml; do
        "$B" --config "$c" -q --out "$tmp/p.csv" --summary "$tmp/p.json" || true
        jq -c --arg c "$c" '{config: $c, who: "plan", iterations, cost, solve_s: (.solve_seconds // .timing.solve_seconds)}' "$tmp/p.json" >>"$tmp/solver.jsonl"
        $PY bench/casadi_ref.py "$c" --out "$tmp/c.csv" --json "$tmp/c.json" 2>/dev/null || true
        jq -c --arg c "$c" '{config: $c, who: "casadi", iterations, cost, ipopt_wall_s, solve_s, build_s, total_s}' \
            "$tmp/c.json" >>"$tmp/solver.jsonl"
    done
done
load "solver end"
cp "$tmp/solver.jsonl" "$out/raw/solver.jsonl"
python3 - "$tmp/solver.jsonl" <<'PY' | tee "$out/solver.md"
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
med = lambda xs: statistics.median(xs)
print("| config | plan iterations | plan Ipopt call ms | CasADi iterations | CasADi Ipopt ms (t_wall_total) "
      "| CasADi opti.solve() ms | CasADi build ms | CasADi total ms | CasADi Ipopt / plan Ipopt |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
for c in dict.fromkeys(r["config"] for r in rows):
    p = [r for r in rows if r["config"] == c and r["who"] == "plan"]
    k = [r for r in rows if r["config"] == c and r["who"] == "casadi"]
    ps, ki = med([r["solve_s"] for r in p]), med([r["ipopt_wall_s"] for r in k])
    print(f"| `{c}` | {p[0]['iterations']} | {1e3 * ps:.1f} | {k[0]['iterations']} | {1e3 * ki:.1f} "
          f"| {1e3 * med([r['solve_s'] for r in k]):.0f} | {1e3 * med([r['build_s'] for r in k]):.0f} "
          f"| {1e3 * med([r['total_s'] for r in k]):.0f} | {ki / ps:.1f}x |")
print(f"\nmedians of {len(p)} runs each")
PY
