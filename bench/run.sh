#!/usr/bin/env bash
# run.sh: the one entry point of plan's benchmarks. Builds what it needs (release plan, the
# bare-C baseline, bench/.venv, the dynamic variant for the static section), then measures and writes
# everything into bench/results/ (markdown tables *.md, raw hyperfine JSON in raw/, scaling.csv,
# scaling.svg, sweep.csv, callbacks.csv, env.txt). BENCHMARKS.md is written by hand from these.
#
# Usage: bash bench/run.sh [--quick] [--rounds R] [--only LIST] [--skip LIST]
#   --quick      fewer rounds and runs (a smoke test of the pipeline; criterion still runs fully,
#                so combine with --skip criterion for a few-minute check)
#   --rounds R   interleaved rounds per comparison (default 5; --quick: 2)
#   --only LIST  comma-separated sections to run (default: all): build, n20, n2000, scaling,
#                options, sweep, callbacks, static, profile, criterion
#   --skip LIST  sections to leave out
# Environment: PLAN_BENCH_JOBS (sweep parallelism, default nproc), HYPERFINE (default hyperfine).
#
# Timing method: hyperfine -N (no shell) for whole-process wall time. hyperfine runs each command's
# runs back to back, so every comparison is split into R rounds; each round runs every command
# (in alternating order) and the tables report the pooled medians plus the median of the
# per-round ratios, which is the side-by-side number on a shared, noisy machine. The machine's
# load (uptime) is logged before and after each section into results/env.txt.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

# The whole script is one compound command, read before it runs: editing run.sh during a run
# cannot change the run.
{
rounds=5
quick=0
only=""
skip=""
while [ $# -gt 0 ]; do
    case "$1" in
        --quick) quick=1; shift ;;
        --rounds) rounds="$2"; shift 2 ;;
        --only) only="$2"; shift 2 ;;
        --skip) skip="$2"; shift 2 ;;
        -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "run.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
[ "$quick" = 1 ] && [ "$rounds" = 5 ] && rounds=2

want() { # section name -> 0 if it should run
    local s="$1"
    if [ -n "$only" ] && [[ ",$only," != *",$s,"* ]]; then return 1; fi
    if [[ ",$skip," == *",$s,"* ]]; then return 1; fi
    return 0
}
# runs per round: q QUICK FULL
q() { if [ "$quick" = 1 ]; then echo "$1"; else echo "$2"; fi; }

HYPERFINE="${HYPERFINE:-hyperfine}"
RES="bench/results"
RAW="$RES/raw"
mkdir -p "$RES" "$RAW"
TMP="$(mktemp -d /tmp/plan-bench.XXXXXX)"
trap 'rm -rf "$TMP"' EXIT
PLAN="target/bench/plan"        # a copy of target/release/plan, so concurrent builds cannot swap it mid-run
PLAN_DYNAMIC="target/bench/plan-dynamic"   # PLAN_STATIC_IPOPT=0: -lipopt
BASE="target/bench/baseline"
PY="bench/.venv/bin/python"
CASADI="$PY bench/casadi_ref.py"
ENV="$RES/env.txt"
BASE_BIN="$BASE"

log() { printf '%s\n' "$*" | tee -a "$ENV" >&2; }
load_note() {
    log "[$(date -u +%FT%TZ)] $1: $(uptime | sed 's/^ *//'); busiest: $(ps -eo pcpu=,comm= --sort=-pcpu | head -3 | awk '{printf "%s %s%%; ", $2, $1}')"
}

need_tool() { # tool apt-package
    command -v "$1" >/dev/null && return 0
    log "installing $2 (for $1)"
    apt-get install -y -qq "$2" >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq "$2" >/dev/null; }
}

# ---------------------------------------------------------------------------------------------
# interleaved hyperfine rounds
#   hf NAME REF "label|runs|warmup|command" ...
# writes $RAW/NAME.rK.json per round and $RES/NAME.md (+ .json) pooled by bench/hfstats.py
hf() {
    local name="$1" ref="$2"
    shift 2
    local specs=("$@") r i idx n="${#@}"
    rm -f "$RAW/$name".r*.json
    for ((r = 1; r <= rounds; r++)); do
        local parts=()
        for ((i = 0; i < n; i++)); do
            # alternate the order between rounds: forward on odd rounds, backward on even ones
            if ((r % 2)); then idx=$i; else idx=$((n - 1 - i)); fi
            local spec="${specs[$idx]}"
            local label="${spec%%|*}" rest="${spec#*|}"
            local runs="${rest%%|*}"; rest="${rest#*|}"
            local warm="${rest%%|*}" cmd="${rest#*|}"
            local part="$TMP/$name.r$r.$idx.json"
            "$HYPERFINE" -N --style none --warmup "$warm" --runs "$runs" \
                --export-json "$part" -n "$label" "$cmd" >/dev/null
            parts+=("$part")
        done
        jq -s '{results: map(.results[])}' "${parts[@]}" >"$RAW/$name.r$r.json"
    done
    python3 bench/hfstats.py --ref "$ref" --title "$name" --json "$RES/$name.json" \
        "$RAW/$name".r*.json | tee "$RES/$name.md"
    {
        echo
        echo "Commands:"
        echo
        for spec in "${specs[@]}"; do
            local label="${spec%%|*}" rest="${spec#*|}"
            rest="${rest#*|}"
            echo "- \`$label\`: \`${rest#*|}\`"
        done
    } >>"$RES/$name.md"
}

summary_field() { # summary.json jq-filter
    jq -r "$2" "$1"
}

# ---------------------------------------------------------------------------------------------
# A full run starts env.txt afresh; a partial one (--only/--skip) appends to it.
if [ -z "$only$skip" ]; then : >"$ENV"; else echo "----" >>"$ENV"; fi
log "plan benchmarks, $(date -u +%FT%TZ), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
log "git: $(git rev-parse --short HEAD 2>/dev/null || echo '?') ($(git --no-optional-locks status --porcelain 2>/dev/null | wc -l) paths modified or untracked)"
log "rounds=$rounds quick=$quick only=${only:-all} skip=${skip:-none}"
load_note start

if want build; then
    need_tool hyperfine hyperfine
    need_tool jq jq
    need_tool parallel parallel
    [ -x /usr/bin/time ] || need_tool /usr/bin/time time
    need_tool valgrind valgrind
    log "building release plan"
    cargo build --release --quiet
    mkdir -p target/bench
    cp target/release/plan "$PLAN"
    make -s -C bench
    if [ ! -x "$PY" ]; then
        bash bench/setup_venv.sh
    fi
    "$PY" -c 'import matplotlib' 2>/dev/null || "$PY" -m pip install -q matplotlib
    log "plan: $("$PLAN" --version 2>&1 | tr '\n' ' ')"
    log "casadi: $("$PY" -c 'import casadi; print(casadi.__version__)')"
    log "hyperfine: $("$HYPERFINE" --version)"
fi
# The Ipopt options plan sets by itself, as plan prints them (--print-config), handed to the
# bare-C baseline too, so that "the floor" always solves with the same options as plan.
[ -x "$PLAN" ] || { echo "run.sh: $PLAN missing: run the build section first" >&2; exit 2; }
BASE_OPTS="$(python3 bench/default_opts.py "$PLAN" configs/default.toml)"
BASE="$BASE_BIN $BASE_OPTS"
log "baseline options (plan's built-in defaults): ${BASE_OPTS:-none}"

# ---------------------------------------------------------------------------------------------
# (i) N = 20 (configs/default.toml): plan vs CasADi vs the bare-C floor, whole process
if want n20; then
    load_note "n20 begin"
    hf n20 plan \
        "plan|$(q 5 10)|3|$PLAN --config configs/default.toml --out $TMP/plan20.csv" \
        "casadi|$(q 3 6)|1|$CASADI configs/default.toml --out $TMP/casadi20.csv" \
        "baseline|$(q 5 10)|3|$BASE --csv $TMP/base20.csv"
    load_note "n20 end"
fi

# (ii) N = 2000, dt = 0.0025 (bench/configs/n2000.toml)
if want n2000; then
    load_note "n2000 begin"
    hf n2000 plan \
        "plan|$(q 1 3)|1|$PLAN --config bench/configs/n2000.toml --out $TMP/plan2000.csv" \
        "casadi|1|0|$CASADI bench/configs/n2000.toml --out $TMP/casadi2000.csv" \
        "baseline|$(q 1 3)|1|$BASE --steps 2000 --dt 0.0025 --csv $TMP/base2000.csv"
    load_note "n2000 end"
fi

# (iii) scaling: N = 20, 200, 2000, 20000 with T = 5 s
if want scaling; then
    load_note "scaling begin"
    echo "N,dt,iterations,plan_median_s,plan_ms_per_iter,plan_solve_s,baseline_iterations,baseline_median_s,baseline_ms_per_iter,plan_over_baseline,plan_peak_rss_kb,baseline_peak_rss_kb" >"$RES/scaling.csv"
    for spec in "20 0.25 10 3" "200 0.025 6 2" "2000 0.0025 2 1" "20000 0.00025 1 0"; do
        read -r N dt runs warm <<<"$spec"
        [ "$quick" = 1 ] && runs=1
        set_args="--set horizon.steps=$N --set horizon.dt=$dt"
        sr=$rounds
        [ "$N" = 20000 ] && [ "$rounds" -gt 3 ] && rounds=3
        hf "scaling_$N" plan \
            "plan|$runs|$warm|$PLAN --config configs/default.toml $set_args --out $TMP/s$N.csv" \
            "baseline|$runs|$warm|$BASE --steps $N --dt $dt --csv $TMP/b$N.csv" >/dev/null
        rounds=$sr
        # shellcheck disable=SC2086
        "$PLAN" --config configs/default.toml $set_args -q --out "$TMP/s$N.csv" --summary "$TMP/s$N.json"
        it=$(summary_field "$TMP/s$N.json" .iterations)
        solve=$(summary_field "$TMP/s$N.json" .solve_seconds)
        bit=$($BASE --steps "$N" --dt "$dt" | sed -n 's/.*iterations=\([0-9]*\).*/\1/p')
        # shellcheck disable=SC2086
        prss=$(/usr/bin/time -v "$PLAN" --config configs/default.toml $set_args -q --out "$TMP/s$N.csv" 2>&1 |
            sed -n 's/.*Maximum resident set size (kbytes): //p')
        brss=$(/usr/bin/time -v $BASE --steps "$N" --dt "$dt" --csv "$TMP/b$N.csv" 2>&1 >/dev/null |
            sed -n 's/.*Maximum resident set size (kbytes): //p')
        jq -r --arg N "$N" --arg dt "$dt" --arg it "$it" --arg bit "$bit" --arg solve "$solve" \
            --arg prss "$prss" --arg brss "$brss" '
            (.rows[] | select(.command == "plan") | .median_s) as $p
            | (.rows[] | select(.command == "baseline") | .median_s) as $b
            | (.rows[] | select(.command == "baseline") | .paired_ratio_median) as $pr
            | [$N, $dt, $it, $p, 1000 * $p / ($it | tonumber), $solve, $bit, $b,
               1000 * $b / ($bit | tonumber), (1 / $pr), $prss, $brss] | @csv' \
            "$RES/scaling_$N.json" | tr -d '"' >>"$RES/scaling.csv"
        log "scaling N=$N: $(tail -1 "$RES/scaling.csv")"
    done
    "$PY" bench/plot_scaling.py "$RES/scaling.csv" "$RES/scaling.svg"
    {
        echo "| N | dt | iterations (plan / C) | plan median s | plan ms/iter | plan solve s | C median s | C ms/iter | plan / C (per-round) | plan peak RSS MiB | C peak RSS MiB |"
        echo "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
        tail -n +2 "$RES/scaling.csv" | awk -F, '{ printf "| %s | %s | %s / %s | %.4f | %.3f | %.4f | %.4f | %.3f | %.3f | %.1f | %.1f |\n",
            $1, $2, $3, $7, $4, $5, $6, $8, $9, $10, $11 / 1024, $12 / 1024 }'
    } | tee "$RES/scaling.md"
    load_note "scaling end"
fi

# (iv) option sets on every config in configs/ (and N = 2000): time, iterations, cost, --compare
if want options; then
    load_note "options begin"
    LEAN="solver.ipopt={mumps_mem_percent=5,min_refinement_steps=0,mumps_scaling=0,mumps_permuting_scaling=0}"
    LEAN_C="--opt mumps_mem_percent=5 --opt min_refinement_steps=0 --opt mumps_scaling=0 --opt mumps_permuting_scaling=0"
    # Ipopt 3.11's own values of the five MUMPS options plan changes by default (pivot order 7:
    # MUMPS's automatic choice, METIS above 10 000 KKT rows, not reproducible between runs).
    IPOPT_DEF="solver.ipopt={mumps_mem_percent=1000,min_refinement_steps=1,mumps_scaling=77,mumps_permuting_scaling=7,mumps_pivot_order=7}"
    # Expanded unquoted below (word splitting only: no brace expansion, no quotes needed).
    declare -A SETS=(
        [default]=""
        [ipopt_defaults]="--set $IPOPT_DEF"
        [lean_mumps]="--set $LEAN"
        [adaptive]="--set solver.ipopt.mu_strategy=adaptive"
    )
    # The baseline's options for the same sets ("default" = plan's built-in defaults).
    declare -A COPTS=(
        [default]="$BASE_OPTS"
        [ipopt_defaults]=""
        [lean_mumps]="$LEAN_C"
        [adaptive]="$BASE_OPTS --opt mu_strategy=adaptive"
    )
    ORDER=(default ipopt_defaults lean_mumps adaptive)
    echo "config,option_set,status,iterations,cost,cost_minus_default,compare_against,compare_passed,compare_max_difference" >"$RES/options.csv"
    for cfg in configs/*.toml bench/configs/n2000.toml; do
        base="$(basename "$cfg" .toml)"
        case "$base" in
            default) ref=tests/reference/seed_default.csv ;;
            *) ref="tests/reference/$base.csv" ;;
        esac
        # Where there is no CasADi reference, compare with plan's own default-options trajectory.
        "$PLAN" --config "$cfg" -q --out "$TMP/opt_${base}_default.csv"
        [ -f "$ref" ] || ref="$TMP/opt_${base}_default.csv"
        ref_label="$ref"
        [[ "$ref" == "$TMP"/* ]] && ref_label="plan default options"
        cost0=""
        specs=()
        for set in "${ORDER[@]}"; do
            # shellcheck disable=SC2086
            "$PLAN" --config "$cfg" ${SETS[$set]} -q --out "$TMP/opt_${base}_$set.csv" \
                --summary "$TMP/opt_${base}_$set.json" --compare "$ref" --tol 1e-6 || true
            s="$TMP/opt_${base}_$set.json"
            cost=$(summary_field "$s" .cost)
            [ -z "$cost0" ] && cost0="$cost"
            echo "$base,$set,$(summary_field "$s" .status),$(summary_field "$s" .iterations),$cost,$(python3 -c "print($cost - $cost0)"),$ref_label,$(summary_field "$s" '.compare.passed'),$(summary_field "$s" '.compare.worst.difference')" >>"$RES/options.csv"
            if [ "$base" = n2000 ]; then r=$(q 1 2); w=1; else r=$(q 5 10); w=2; fi
            specs+=("plan:$set|$r|$w|$PLAN --config $cfg ${SETS[$set]} --out $TMP/o.csv")
            if [ "$base" = default ]; then
                specs+=("C:$set|$r|$w|$BASE_BIN ${COPTS[$set]} --csv $TMP/oc.csv")
            elif [ "$base" = n2000 ]; then
                specs+=("C:$set|$r|$w|$BASE_BIN --steps 2000 --dt 0.0025 ${COPTS[$set]} --csv $TMP/oc.csv")
            fi
        done
        hf "options_$base" "plan:default" "${specs[@]}"
    done
    column -s, -t "$RES/options.csv" >&2
    load_note "options end"
fi

# (v) sweep throughput: 500 runs, GNU parallel -j2 vs a serial loop
if want sweep; then
    load_note "sweep begin"
    jobs="${PLAN_BENCH_JOBS:-$(nproc)}"
    reps=$(q 1 3)
    runs=$(q 100 500)
    echo "rep,mode,jobs,runs,failed,seconds,runs_per_s" >"$RES/sweep.csv"
    for ((r = 1; r <= reps; r++)); do
        for mode in serial parallel xargs; do
            case "$mode" in
                serial) args=(--serial) ;;
                parallel) args=(--jobs "$jobs") ;;
                xargs) args=(--xargs "$jobs") ;;
            esac
            line=$(bash bench/sweep.sh "${args[@]}" --runs "$runs" --plan "$PLAN" --out "$TMP/sweep_$mode")
            log "sweep rep $r: $line"
            echo "$line" | awk -v r="$r" '{ for (i = 1; i <= NF; i++) { split($i, kv, "="); v[kv[1]] = kv[2] }
                printf "%s,%s,%s,%s,%s,%s,%s\n", r, v["mode"], v["jobs"], v["runs"], v["failed"], v["seconds"], v["runs_per_s"] }' >>"$RES/sweep.csv"
        done
    done
    cp "$TMP/sweep_parallel/table.csv" "$RES/sweep_table.csv"
    python3 - "$RES/sweep.csv" <<'EOF' | tee "$RES/sweep.md"
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
modes = [m for m in ("serial", "parallel", "xargs") if any(r["mode"] == m for r in rows)]
med = {m: statistics.median(float(r["runs_per_s"]) for r in rows if r["mode"] == m) for m in modes}
reps = {}
for r in rows:
    reps.setdefault(r["rep"], {})[r["mode"]] = float(r["runs_per_s"])
print("| mode | reps | runs per rep | failed | median runs/s | median / serial | per-rep ratios to serial |")
print("|---|---:|---:|---:|---:|---:|---|")
for m in modes:
    rs = [r for r in rows if r["mode"] == m]
    ratios = [p[m] / p["serial"] for p in reps.values() if m in p and "serial" in p]
    label = {"serial": "serial loop", "parallel": f"GNU parallel -j{rs[0]['jobs']}", "xargs": f"xargs -P{rs[0]['jobs']}"}[m]
    print(f"| {label} | {len(rs)} | {rs[0]['runs']} | {max(int(r['failed']) for r in rs)} | {med[m]:.2f} | "
          f"{med[m] / med['serial']:.2f} | {', '.join(f'{x:.2f}' for x in ratios)} |")
EOF
    load_note "sweep end"
fi

# (vi) callback share: callgrind (instructions, inclusive) and perf cpu-clock samples by library
if want callbacks; then
    load_note "callbacks begin"
    out="$RES/callbacks.csv"
    first=--header
    : >"$out"
    for spec in "20 0.25" "2000 0.0025"; do
        read -r N dt <<<"$spec"
        valgrind --tool=callgrind --callgrind-out-file="$TMP/cg_plan_$N.out" \
            "$PLAN" --config configs/default.toml --set horizon.steps="$N" --set horizon.dt="$dt" -q \
            --out "$TMP/cg.csv" 2>/dev/null
        python3 bench/callgrind_share.py $first --label "plan N=$N" "$TMP/cg_plan_$N.out" >>"$out"
        first=""
        valgrind --tool=callgrind --callgrind-out-file="$TMP/cg_base_$N.out" \
            $BASE --steps "$N" --dt "$dt" --csv "$TMP/cgb.csv" >/dev/null 2>&1
        python3 bench/callgrind_share.py --label "baseline N=$N" \
            --callbacks '^(eval_f|eval_grad_f|eval_g|eval_jac_g|eval_h)$' "$TMP/cg_base_$N.out" >>"$out"
        cp "$TMP/cg_plan_$N.out" "$RAW/callgrind.plan.$N.out"
    done
    column -s, -t "$out" >&2
    if perf record -q -e cpu-clock -o "$TMP/probe.data" true >/dev/null 2>&1; then
        for spec in "20 0.25 40" "2000 0.0025 3"; do
            read -r N dt reps <<<"$spec"
            perf record -q -e cpu-clock -F 4000 -o "$TMP/perf_$N.data" -- bash -c \
                "for i in \$(seq $reps); do $PLAN --config configs/default.toml --set horizon.steps=$N --set horizon.dt=$dt -q --out $TMP/p.csv; done" \
                >/dev/null 2>&1
            # Percentages are of all samples (the bash loop around the runs is < 2%).
            { perf report -i "$TMP/perf_$N.data" --sort comm,dso --no-children --stdio 2>/dev/null || true; } |
                awk '$2 == "plan" && $1 ~ /%$/ && n++ < 20' >"$RES/perf_dso_$N.txt"
            { perf report -i "$TMP/perf_$N.data" --sort comm,dso,sym --no-children --stdio 2>/dev/null || true; } |
                awk '$2 == "plan" && $1 ~ /%$/ && n++ < 40' >"$RES/perf_sym_$N.txt"
            log "perf N=$N (cpu-clock samples of the plan processes, by library):"
            sed 's/^/    /' "$RES/perf_dso_$N.txt" | tee -a "$ENV" >&2
        done
    else
        log "perf record does not work here; callgrind numbers only"
    fi
    load_note "callbacks end"
fi

# (vii) the static link (build.rs's default) against the dynamic one (PLAN_STATIC_IPOPT=0,
#       -lipopt): the CSV bytes of every config, N = 20 with the bare-C baseline linked both ways,
#       and N = 2000
if want static; then
    load_note "static begin"
    log "building release plan (the default, static link) and the dynamic variant into target/dynamic"
    if cargo build --release --quiet &&
        PLAN_STATIC_IPOPT=0 CARGO_TARGET_DIR=target/dynamic cargo build --release --quiet; then
        mkdir -p target/bench
        cp target/release/plan "$PLAN"
        cp target/dynamic/release/plan "$PLAN_DYNAMIC"
        make -s -C bench && make -s -C bench static
        for bin in "$PLAN" "$PLAN_DYNAMIC"; do
            log "$bin: $("$bin" --version); $(stat -c %s "$bin") bytes; $(ldd "$bin" | wc -l) shared objects: $(ldd "$bin" | awk '{print $1}' | tr '\n' ' ')"
        done
        "$PLAN" --config configs/default.toml -q --out "$TMP/st.csv" \
            --compare tests/reference/seed_default.csv --tol 1e-6 && log "static build: --compare passed"
        for cfg in configs/*.toml bench/configs/n2000.toml; do
            "$PLAN" --config "$cfg" -q --out "$TMP/st.csv"
            "$PLAN_DYNAMIC" --config "$cfg" -q --out "$TMP/dy.csv"
            if cmp -s "$TMP/st.csv" "$TMP/dy.csv"; then
                log "$cfg: static and dynamic CSV identical (sha256 $(sha256sum <"$TMP/st.csv" | cut -c1-16))"
            else
                log "$cfg: static and dynamic CSV DIFFER"
            fi
        done
        hf static plan-dynamic \
            "plan-dynamic|$(q 5 15)|3|$PLAN_DYNAMIC --config configs/default.toml --out $TMP/d.csv" \
            "plan|$(q 5 15)|3|$PLAN --config configs/default.toml --out $TMP/s.csv" \
            "baseline|$(q 5 15)|3|$BASE --csv $TMP/b.csv" \
            "baseline-static|$(q 5 15)|3|target/bench/baseline-static $BASE_OPTS --csv $TMP/bs.csv"
        hf static_n2000 plan-dynamic \
            "plan-dynamic|$(q 1 4)|1|$PLAN_DYNAMIC --config bench/configs/n2000.toml --out $TMP/d2000.csv" \
            "plan|$(q 1 4)|1|$PLAN --config bench/configs/n2000.toml --out $TMP/s2000.csv"
    else
        log "static or dynamic build FAILED (see the cargo output above)"
    fi
    load_note "static end"
fi

# (vii-b) release-profile settings against the default [profile.release]: fat LTO with one
#         codegen unit, and one codegen unit alone, each built into a target directory of its own
#         (target/profile-NAME, so a second run rebuilds nothing); CSV bytes of every config and
#         N = 20, N = 2000 side by side
if want profile; then
    load_note "profile begin"
    cargo build --release --quiet
    mkdir -p target/bench
    cp target/release/plan "$PLAN"
    variants=()
    for variant in "lto-fat-cgu1:fat:1" "cgu1:false:1"; do
        name="${variant%%:*}" rest="${variant#*:}"
        log "building plan-$name (CARGO_PROFILE_RELEASE_LTO=${rest%%:*} CARGO_PROFILE_RELEASE_CODEGEN_UNITS=${rest#*:}) into target/profile-$name"
        CARGO_PROFILE_RELEASE_LTO="${rest%%:*}" CARGO_PROFILE_RELEASE_CODEGEN_UNITS="${rest#*:}" \
            CARGO_TARGET_DIR="target/profile-$name" cargo build --release --quiet
        cp "target/profile-$name/release/plan" "target/bench/plan-$name"
        log "plan-$name: $(stat -c %s "target/bench/plan-$name") bytes (default: $(stat -c %s "$PLAN"))"
        for cfg in configs/*.toml bench/configs/n2000.toml; do
            "$PLAN" --config "$cfg" -q --out "$TMP/p0.csv"
            "target/bench/plan-$name" --config "$cfg" -q --out "$TMP/p1.csv"
            if cmp -s "$TMP/p0.csv" "$TMP/p1.csv"; then
                log "$cfg: plan-$name CSV identical to the default profile's"
            else
                log "$cfg: plan-$name CSV DIFFERS from the default profile's"
            fi
        done
        variants+=("$name")
    done
    specs20=("plan|$(q 5 15)|3|$PLAN --config configs/default.toml --out $TMP/p.csv")
    specs2000=("plan|$(q 1 4)|1|$PLAN --config bench/configs/n2000.toml --out $TMP/p2000.csv")
    for name in "${variants[@]}"; do
        specs20+=("plan-$name|$(q 5 15)|3|target/bench/plan-$name --config configs/default.toml --out $TMP/p-$name.csv")
        specs2000+=("plan-$name|$(q 1 4)|1|target/bench/plan-$name --config bench/configs/n2000.toml --out $TMP/p2000-$name.csv")
    done
    hf profile plan "${specs20[@]}"
    hf profile_n2000 plan "${specs2000[@]}"
    load_note "profile end"
fi

# (viii) criterion: callback cost per iteration and in-process solves (benches/solve.rs)
if want criterion; then
    load_note "criterion begin"
    cargo bench --bench solve 2>&1 | tee "$TMP/criterion.log" >&2 || log "cargo bench FAILED (see above)"
    grep -E '^(callbacks|solve)/|time:|thrpt:' "$TMP/criterion.log" >"$RES/criterion.txt" || true
    load_note "criterion end"
fi

load_note done
echo "results in $RES/" >&2
exit 0
}
