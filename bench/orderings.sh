#!/usr/bin/env bash
# orderings.sh: MUMPS fill-reducing orderings (Ipopt's mumps_pivot_order) side by side at
# N = 20, 2000 and 20000, and whether each gives the same bytes in every run.
#
# Usage: bash bench/orderings.sh [--rounds R] [--out DIR]   (default 5 rounds, bench/results/orderings)
# Each round is one hyperfine run with every ordering (reversed on even rounds); bench/hfstats.py
# pools the rounds (medians, per-round ratios against 7, MUMPS's automatic choice), for wall time
# and for CPU time (user + system; steadier when other processes load the machine). The release
# binary is copied first so a concurrent cargo build cannot swap it mid-run.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROUNDS=5
OUT=bench/results/orderings
while [ $# -gt 0 ]; do
    case "$1" in
        --rounds) ROUNDS="$2"; shift 2 ;;
        --out) OUT="$2"; shift 2 ;;
        *) echo "orderings.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
mkdir -p "$OUT/raw"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
cargo build --release --quiet
cp target/release/plan "$TMP/plan"
ORDERS=(7 0 2 4 6)   # automatic (METIS here), AMD, AMF, PORD, QAMD; 1 (user-given) fails, 3 SCOTCH, 5 METIS
declare -A SPEC=(
    [20]="|--warmup 3 --runs 10"
    [2000]="--set horizon.steps=2000 --set horizon.dt=0.0025|--warmup 1 --runs 3"
    [20000]="--set horizon.steps=20000 --set horizon.dt=0.00025|--warmup 0 --runs 1"
)
{
    echo "date: $(date -u +%FT%TZ)  commit: $(git rev-parse --short HEAD)  nproc: $(nproc)"
    for n in 20 2000 20000; do
        IFS='|' read -r extra hf <<<"${SPEC[$n]}"
        echo "== N = $n: load before: $(cut -d' ' -f1-3 /proc/loadavg)"
        for r in $(seq 1 "$ROUNDS"); do
            list=("${ORDERS[@]}")
            if [ $((r % 2)) -eq 0 ]; then list=(6 4 2 0 7); fi
            cmds=()
            for o in "${list[@]}"; do
                cmds+=(-n "order=$o" "$TMP/plan --config configs/default.toml $extra --set solver.ipopt.mumps_pivot_order=$o -q --out $TMP/n$n.o$o.r$r.csv")
            done
            # shellcheck disable=SC2086
            hyperfine -N --style none $hf --export-json "$OUT/raw/n$n.r$r.json" "${cmds[@]}" >/dev/null
        done
        echo "== N = $n: load after: $(cut -d' ' -f1-3 /proc/loadavg)"
        python3 bench/hfstats.py --ref order=7 --title "N = $n, mumps_pivot_order, wall time" --json "$OUT/n$n.json" \
            "$OUT"/raw/n$n.r*.json
        echo
        python3 bench/hfstats.py --cpu --ref order=7 --title "N = $n, mumps_pivot_order" --json "$OUT/n$n.cpu.json" \
            "$OUT"/raw/n$n.r*.json
        echo "CSV sha256 per ordering (one line per distinct hash; the rounds' runs are separate processes):"
        for o in "${ORDERS[@]}"; do
            echo "  order=$o: $(sha256sum "$TMP"/n$n.o$o.r*.csv | cut -c1-16 | sort | uniq -c | tr -s ' ' | tr '\n' ';')"
        done
    done
} | tee "$OUT/summary.md"
