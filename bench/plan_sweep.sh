#!/usr/bin/env bash
# plan_sweep.sh: the `plan sweep` benchmark of issue 10 (BENCHMARKS.md section (ix)).
#
#   grid    bench/sweep/grid500.toml (N = 20, 500 points), R interleaved rounds of
#           (a) the README's `xargs -P2` recipe: one `plan --set … -q --out … --summary …`
#               process per point,
#           (b) `plan sweep --jobs 2` (cold), (c) `plan sweep --jobs 2 --warm-start neighbour`;
#           order a b c on odd rounds, c b a on even ones, after one discarded warm-up round.
#           Every round cmp's all 500 xargs CSVs against the cold sweep's trajectories/.
#   optima  cold against warm results of the last round: cost, trajectory and obstacle side
#           per point (bench/sweep_optima.py); then the same for bench/sweep/grid500_goal_fastest.toml
#           (the same points, the goal fastest), solved cold and warm once, untimed.
#   random  bench/sweep/random10k.toml with --jobs 2 under /usr/bin/time -v, sampling VmHWM of
#           the coordinator and of each worker from /proc every 0.1 s.
#   big     100 000 points: (1) a 1-D grid whose last point is invalid, timed until exit 2;
#           (1b) the same with a 6-key [zip] (the last point invalid);
#           (2) a valid 100 000-point random spec, timed until the journal's first record,
#           then stopped with SIGTERM. Each 3 times.
#
# Usage: bench/plan_sweep.sh [--rounds R] [--plan BIN] [--only grid,optima,random,big] [--keep DIR]
#   --rounds R   timed rounds of the grid comparison (default 7)
#   --plan BIN   the plan binary (default: a copy of target/release/plan; build it first with
#                `cargo build --release`)
#   --only LIST  run only these parts (optima needs grid's output of the same run)
#   --keep DIR   work in DIR and keep it (default: a temporary directory, deleted at the end)
# Writes bench/results/sweep/: grid_rounds.csv, grid.md, cold_results.csv, warm_results.csv,
# optima.csv, optima.md, optima_goal_fastest.{csv,md}, random.md, random_rss.csv,
# random_sweep.json, big.csv, big.md, big_invalid_stderr.txt, env.txt (the load log: started
# afresh by a run of every part, appended to by --only).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

rounds=7
plan=""
only="grid,optima,random,big"
keep=""
while [ $# -gt 0 ]; do
    case "$1" in
        --rounds) rounds="$2"; shift 2 ;;
        --plan) plan="$2"; shift 2 ;;
        --only) only="$2"; shift 2 ;;
        --keep) keep="$2"; shift 2 ;;
        -h|--help) sed -n '2,29p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "plan_sweep.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
want() { case ",$only," in *",$1,"*) return 0 ;; *) return 1 ;; esac; }

RES="bench/results/sweep"
mkdir -p "$RES"
if [ -n "$keep" ]; then
    work="$keep"; mkdir -p "$work"
else
    work="$(mktemp -d /tmp/plan-sweep-bench.XXXXXX)"
    trap 'rm -rf "$work"' EXIT
fi
if [ -z "$plan" ]; then
    [ -x target/release/plan ] || { echo "plan_sweep.sh: no target/release/plan (cargo build --release)" >&2; exit 2; }
    # A private copy, so that a concurrent `cargo build` cannot swap the binary mid-run.
    cp target/release/plan "$work/plan"
    plan="$work/plan"
fi
plan="$(cd "$(dirname "$plan")" && pwd)/$(basename "$plan")"
base="configs/default.toml"
grid_spec="bench/sweep/grid500.toml"
random_spec="bench/sweep/random10k.toml"

now() { date +%s.%N; }
load() { cut -d' ' -f1-3 /proc/loadavg; }
note() { echo "$(date -u +%H:%M:%S) load $(load): $*" | tee -a "$RES/env.txt" >&2; }

# A run of every part starts the load log afresh; a run of some parts appends to it.
[ "$only" = "grid,optima,random,big" ] && : >"$RES/env.txt"
{
    echo "# bench/plan_sweep.sh --rounds $rounds --only $only: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "commit $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- src ffi Cargo.toml Cargo.lock build.rs || echo ' (src modified)')"
    echo "plan $("$plan" --version | tr '\n' ' ')"
    echo "nproc $(nproc); $(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //')"
} >>"$RES/env.txt"

# ---------------------------------------------------------------------------------------------
# grid: xargs recipe vs cold sweep vs warm sweep
# ---------------------------------------------------------------------------------------------
# One xargs line per point, in point order, named as the sweep names its trajectories. The point
# values come from the spec through the sweep itself: results.csv of a --no-trajectories run is
# not needed; the grid is small enough to expand here in the same order (last key fastest).
args="$work/xargs_args.txt"
python3 - "$grid_spec" "$args" <<'EOF'
import sys, tomllib
spec = tomllib.load(open(sys.argv[1], "rb"))
grid = spec["grid"]
keys = list(grid)
assert keys == ["goal.position", "weights.obstacle"], keys
out = open(sys.argv[2], "w")
p = 0
for g in grid["goal.position"]:
    for w in grid["weights.obstacle"]:
        name = f"{p:06d}"
        out.write(f"--set goal.position=[{g[0]},{g[1]}] --set weights.obstacle={w} "
                  f"--out DIR/{name}.csv --summary DIR/{name}.json\n")
        p += 1
assert p == 500
EOF

run_xargs() { # DIR
    local dir="$1"
    rm -rf "$dir"; mkdir -p "$dir"
    sed "s#DIR/#$dir/#g" "$args" >"$dir.args"
    # The README's recipe: xargs -P2, one plan process per point. plan exits 1 or 4 for a point
    # that did not converge or missed a requirement; xargs then exits 123 and the summaries say
    # which. Anything else is a failure of the benchmark.
    local rc=0
    xargs -P2 -L1 "$plan" --config "$base" -q <"$dir.args" || rc=$?
    [ "$rc" = 0 ] || [ "$rc" = 123 ] || { echo "plan_sweep.sh: xargs exited $rc" >&2; exit 1; }
}
run_sweep() { # DIR [flags]
    local dir="$1"; shift
    rm -rf "$dir"
    local rc=0
    "$plan" sweep "$grid_spec" --out-dir "$dir" --jobs 2 -q "$@" || rc=$?
    [ "$rc" = 0 ] || [ "$rc" = 1 ] || { echo "plan_sweep.sh: plan sweep exited $rc" >&2; exit 1; }
}
identical() { # XARGS_DIR SWEEP_DIR -> "same/total"
    local same=0 total=0 f
    for f in "$1"/*.csv; do
        total=$((total + 1))
        cmp -s "$f" "$2/trajectories/000/$(basename "$f")" && same=$((same + 1)) # 500 points: all in 000/
    done
    # Points the sweep wrote that xargs did not (or the other way round) count as different.
    local swept; swept=$(find "$2/trajectories" -name '*.csv' | wc -l)
    [ "$swept" = "$total" ] || total=$((total > swept ? total : swept))
    echo "$same/$total"
}

if want grid; then
    note "grid begin ($rounds rounds + warm-up)"
    echo "round,mode,points,seconds,points_per_s,solve_points_per_s,solve_seconds,not_exit0,identical_to_xargs,load1" >"$RES/grid_rounds.csv"
    declare -A secs=()
    for r in $(seq 0 "$rounds"); do
        if [ $((r % 2)) = 1 ]; then order="xargs cold warm"; else order="warm cold xargs"; fi
        for mode in $order; do
            t0=$(now)
            case "$mode" in
                xargs) run_xargs "$work/xargs" ;;
                cold) run_sweep "$work/cold" ;;
                # (no cold checks: the throughput of warm starts alone, as measured before
                # --warm-start-check existed; its default 10 adds about one solve in ten)
                warm) run_sweep "$work/warm" --warm-start neighbour --warm-start-check 0 ;;
            esac
            t1=$(now)
            secs[$mode]=$(echo "$t1 - $t0" | bc -l)
        done
        # Checks (outside the timed part).
        x_fail=$(jq -s '[.[] | select(.exit_code != 0)] | length' "$work"/xargs/*.json)
        c_fail=$(jq '.counts.by_exit_code | to_entries | map(select(.key != "0") | .value) | add // 0' "$work/cold/sweep.json")
        w_fail=$(jq '.counts.by_exit_code | to_entries | map(select(.key != "0") | .value) | add // 0' "$work/warm/sweep.json")
        same_cold=$(identical "$work/xargs" "$work/cold")
        same_warm=$(identical "$work/xargs" "$work/warm")
        c_rate=$(jq .timing.points_per_second "$work/cold/sweep.json")
        w_rate=$(jq .timing.points_per_second "$work/warm/sweep.json")
        c_solve=$(jq .timing.solve_seconds "$work/cold/sweep.json")
        w_solve=$(jq .timing.solve_seconds "$work/warm/sweep.json")
        l=$(cut -d' ' -f1 /proc/loadavg)
        label=$r; [ "$r" = 0 ] && label=warmup
        awk -v r="$label" -v tx="${secs[xargs]}" -v tc="${secs[cold]}" -v tw="${secs[warm]}" -v cr="$c_rate" -v wr="$w_rate" \
            -v cs="$c_solve" -v ws="$w_solve" -v xf="$x_fail" -v cf="$c_fail" -v wf="$w_fail" -v sc="$same_cold" -v sw="$same_warm" -v l="$l" 'BEGIN {
            printf "%s,xargs,500,%.3f,%.2f,,,%d,,%s\n", r, tx, 500 / tx, xf, l
            printf "%s,cold,500,%.3f,%.2f,%.2f,%.3f,%d,%s,%s\n", r, tc, 500 / tc, cr, cs, cf, sc, l
            printf "%s,warm,500,%.3f,%.2f,%.2f,%.3f,%d,%s,%s\n", r, tw, 500 / tw, wr, ws, wf, sw, l }' >>"$RES/grid_rounds.csv"
        note "grid round $label: xargs ${secs[xargs]}s cold ${secs[cold]}s ($same_cold identical) warm ${secs[warm]}s"
    done
    # A few warm points against the single run the README says they equal:
    # plan --config BASE --set … --init trajectories/(p-1).csv.
    warm_checked=0; warm_same=0
    for p in 1 2 7 15 21 33 101 250 333 499; do
        row=$(python3 -c "import csv,sys; r=list(csv.DictReader(open('$work/warm/results.csv')))[$p]; print(r['start'], r['warm_from'])")
        read -r start from <<<"$row"
        [ "$start" = warm ] || continue
        line=$(sed -n "$((p + 1))p" "$args" | sed "s#DIR/#$work/one_#g")
        # shellcheck disable=SC2086
        "$plan" --config "$base" -q $line --init "$work/warm/trajectories/000/$(printf %06d "$from").csv" || true
        warm_checked=$((warm_checked + 1))
        cmp -s "$work/one_$(printf %06d "$p").csv" "$work/warm/trajectories/000/$(printf %06d "$p").csv" && warm_same=$((warm_same + 1))
    done
    echo "$warm_same/$warm_checked" >"$work/warm_single_check.txt"
    note "grid end: warm points equal to plan --init of their neighbour: $warm_same/$warm_checked"
    cp "$work/cold/results.csv" "$RES/cold_results.csv"
    cp "$work/warm/results.csv" "$RES/warm_results.csv"
    python3 - "$RES/grid_rounds.csv" "$work/warm_single_check.txt" >"$RES/grid.md" <<'EOF'
import csv, statistics as st, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["round"] != "warmup"]
by = {}
for r in rows:
    by.setdefault(r["round"], {})[r["mode"]] = r
rounds = sorted(by, key=int)
med = lambda xs: st.median(xs)
print("| round | xargs -P2 points/s | cold sweep points/s | warm sweep points/s | cold / xargs | warm / xargs | warm / cold | cold identical to xargs | load1 |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
ratios = {"c": [], "w": [], "wc": []}
for k in rounds:
    x, c, w = (float(by[k][m]["points_per_s"]) for m in ("xargs", "cold", "warm"))
    ratios["c"].append(c / x); ratios["w"].append(w / x); ratios["wc"].append(w / c)
    print(f"| {k} | {x:.1f} | {c:.1f} | {w:.1f} | {c/x:.2f} | {w/x:.2f} | {w/c:.2f} | {by[k]['cold']['identical_to_xargs']} | {by[k]['cold']['load1']} |")
mx, mc, mw = (med([float(by[k][m]["points_per_s"]) for k in rounds]) for m in ("xargs", "cold", "warm"))
print(f"| **median** | **{mx:.1f}** | **{mc:.1f}** | **{mw:.1f}** | **{med(ratios['c']):.2f}** | **{med(ratios['w']):.2f}** | **{med(ratios['wc']):.2f}** | | |")
print()
sx, sc, sw = (med([float(by[k][m]["seconds"]) for k in rounds]) for m in ("xargs", "cold", "warm"))
print(f"Median wall seconds for 500 points: xargs {sx:.3f}, cold {sc:.3f}, warm {sw:.3f}. "
      f"Ratios of medians: cold/xargs {mc/mx:.2f}, warm/xargs {mw/mx:.2f}. "
      f"Per-round ratio ranges: cold/xargs [{min(ratios['c']):.2f}, {max(ratios['c']):.2f}], "
      f"warm/xargs [{min(ratios['w']):.2f}, {max(ratios['w']):.2f}].")
print()
sp = [float(by[k][m]["solve_points_per_s"]) for k in rounds for m in ("cold",)]
wp = [float(by[k][m]["solve_points_per_s"]) for k in rounds for m in ("warm",)]
print(f"sweep.json timing.points_per_second (solve phase only, after validation): cold median {med(sp):.1f}, warm median {med(wp):.1f}.")
nx = [int(by[k]["xargs"]["not_exit0"]) for k in rounds]
print(f"Points with exit code != 0: xargs {max(nx)}, cold {max(int(by[k]['cold']['not_exit0']) for k in rounds)}, warm {max(int(by[k]['warm']['not_exit0']) for k in rounds)} (max over rounds).")
for m in ("cold", "warm"):
    solve = med([float(by[k][m]["solve_seconds"]) for k in rounds])
    wall = med([float(by[k][m]["seconds"]) for k in rounds])
    print(f"{m}: summed per-point solve_seconds (sweep.json) median {solve:.3f} s, i.e. {solve / 2:.3f} s per worker "
          f"against {wall:.3f} s wall: {100 * (1 - solve / 2 / wall):.0f} % of the 2 workers' wall time is outside the solves "
          f"(validation, spawning, idle tail, CSV/journal, syncfs, publishing).")
print(f"Warm trajectories equal (cmp) to `plan --init trajectories/(p-1).csv` of the same point: {open(sys.argv[2]).read().strip()} points checked.")
EOF
    cat "$RES/grid.md" >&2
fi

# ---------------------------------------------------------------------------------------------
# optima: does the warm start land elsewhere than a cold start?
# ---------------------------------------------------------------------------------------------
if want optima; then
    if [ ! -d "$work/cold/trajectories" ] || [ ! -d "$work/warm/trajectories" ]; then
        echo "plan_sweep.sh: optima needs the grid part of the same run (--only grid,optima)" >&2; exit 2
    fi
    python3 bench/sweep_optima.py "$work/cold" "$work/warm" "$base" "$RES/optima.csv" >"$RES/optima.md"
    cat "$RES/optima.md" >&2
    # The same 500 points with the goal fastest: chains that cross the cold start's side changes.
    note "optima goal-fastest begin"
    t="bench/sweep/grid500_goal_fastest.toml"
    for m in none neighbour; do
        rm -rf "$work/gf_$m"
        rc=0; "$plan" sweep "$t" --out-dir "$work/gf_$m" --jobs 2 -q --warm-start "$m" || rc=$?
        [ "$rc" = 0 ] || [ "$rc" = 1 ] || { echo "plan_sweep.sh: plan sweep $t exited $rc" >&2; exit 1; }
    done
    python3 bench/sweep_optima.py "$work/gf_none" "$work/gf_neighbour" "$base" "$RES/optima_goal_fastest.csv" >"$RES/optima_goal_fastest.md"
    cat "$RES/optima_goal_fastest.md" >&2
    note "optima goal-fastest end"
fi

# ---------------------------------------------------------------------------------------------
# random: 10 000 points, --jobs 2, points/s and peak RSS per process
# ---------------------------------------------------------------------------------------------
hwm() { awk '/^VmHWM/ { print $2 }' "/proc/$1/status" 2>/dev/null || true; }
if want random; then
    note "random begin"
    dir="$work/random"; rm -rf "$dir"
    echo "pid,role,vmhwm_kib" >"$work/rss_samples.csv"
    t0=$(now)
    /usr/bin/time -v -o "$work/random_time.txt" "$plan" sweep "$random_spec" --out-dir "$dir" --jobs 2 -q &
    timer=$!
    declare -A peak=()
    coord=""
    while kill -0 "$timer" 2>/dev/null; do
        [ -n "$coord" ] || coord=$(pgrep -P "$timer" | head -1 || true)
        if [ -n "$coord" ]; then
            v=$(hwm "$coord"); [ -n "$v" ] && [ "$v" -gt "${peak[c$coord]:-0}" ] && peak[c$coord]=$v
            for w in $(pgrep -P "$coord" || true); do
                v=$(hwm "$w"); [ -n "$v" ] && [ "$v" -gt "${peak[w$w]:-0}" ] && peak[w$w]=$v
            done
        fi
        sleep 0.1
    done
    rc=0; wait "$timer" || rc=$?
    t1=$(now)
    [ "$rc" = 0 ] || [ "$rc" = 1 ] || { echo "plan_sweep.sh: random sweep exited $rc" >&2; cat "$work/random_time.txt" >&2; exit 1; }
    for k in "${!peak[@]}"; do
        role=worker; [ "${k:0:1}" = c ] && role=coordinator
        echo "${k:1},$role,${peak[$k]}"
    done | sort -t, -k2,2 -k1,1n >>"$work/rss_samples.csv"
    cp "$work/rss_samples.csv" "$RES/random_rss.csv"
    jq 'del(.spec)' "$dir/sweep.json" >"$RES/random_sweep.json"
    time_max=$(awk -F': ' '/Maximum resident set size/ { print $2 }' "$work/random_time.txt")
    time_wall=$(awk -F': ' '/Elapsed \(wall clock\)/ { print $2 }' "$work/random_time.txt")
    ntraj=$(find "$dir/trajectories" -name '*.csv' | wc -l)
    python3 - "$RES/random_rss.csv" "$dir/sweep.json" "$t0" "$t1" "$time_max" "$time_wall" "$ntraj" >"$RES/random.md" <<'EOF'
import csv, json, sys
rss = list(csv.DictReader(open(sys.argv[1])))
s = json.load(open(sys.argv[2]))
wall = float(sys.argv[4]) - float(sys.argv[3])
c = s["counts"]
workers = [int(r["vmhwm_kib"]) for r in rss if r["role"] == "worker"]
coord = [int(r["vmhwm_kib"]) for r in rss if r["role"] == "coordinator"]
mib = lambda k: f"{k / 1024:.1f} MiB"
print(f"| points | converged | not converged | exit code != 0 | trajectories written | wall s | points/s (wall) | points/s (sweep.json, solve phase) |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|")
bad = sum(v for k, v in c["by_exit_code"].items() if k != "0")
print(f"| {s['points']} | {c['converged']} | {c['not_converged']} | {bad} | {sys.argv[7]} | {wall:.1f} | **{s['points'] / wall:.1f}** | {s['timing']['points_per_second']:.1f} |")
print()
print(f"Statuses: {json.dumps(c['by_status'])}; collisions {c['collisions']}, goal missed {c['goal_missed']}.")
print()
print(f"Peak RSS (VmHWM from /proc/PID/status, sampled every 0.1 s; the last sample before each process ended): "
      f"coordinator {', '.join(mib(k) for k in coord)}; workers {', '.join(mib(k) for k in workers)} ({len(workers)} worker processes). "
      f"/usr/bin/time -v on the coordinator (ru_maxrss of it and its waited-for children, the largest of them): {mib(int(sys.argv[5]))}; wall {sys.argv[6]}.")
EOF
    cat "$RES/random.md" >&2
    rm -rf "$dir"
    note "random end"
fi

# ---------------------------------------------------------------------------------------------
# big: 100 000 points, expansion + validation
# ---------------------------------------------------------------------------------------------
if want big; then
    note "big begin"
    # (1) A 1-D grid of 100 000 obstacle weights whose last one (-1) is invalid: the sweep
    # expands and validates all points, then exits 2 having written nothing.
    python3 - "$work/big_invalid.toml" "$root/$base" <<'EOF'
import sys
w = ", ".join(str(1 + i * 0.01) for i in range(99999))
open(sys.argv[1], "w").write(f'config = "{sys.argv[2]}"\n[grid]\n"weights.obstacle" = [{w}, -1]\n')
EOF
    # (1b) 100 000 points of 6 keys each (a [zip] of the obstacle's corners, the goal and the
    # weight), the last one invalid: the per-point work of validating a 6-key spec.
    python3 - "$work/big_zip_invalid.toml" "$root/$base" <<'EOF2'
import sys
n = 100000
cols = {
    "obstacles.0.min.0": [3.0 + (i % 997) * 0.0015 for i in range(n)],
    "obstacles.0.min.1": [2.0 + (i % 991) * 0.0015 for i in range(n)],
    "obstacles.0.max.0": [5.5 + (i % 983) * 0.0015 for i in range(n)],
    "obstacles.0.max.1": [4.5 + (i % 977) * 0.0015 for i in range(n)],
    "goal.position.0": [9.0 + (i % 971) * 0.002 for i in range(n)],
    "weights.obstacle": [100 + i % 1000 for i in range(n - 1)] + [-1],
}
with open(sys.argv[1], "w") as f:
    f.write(f'config = "{sys.argv[2]}"\n[zip]\n')
    for k, v in cols.items():
        f.write(f'"{k}" = [{", ".join(repr(round(x, 6)) for x in v)}]\n')
EOF2
    # (2) The same count as a valid random spec (random10k.toml's draws, count 100 000).
    sed -e "s#^config = .*#config = \"$root/$base\"#" -e 's/^count = 10000/count = 100000/' "$random_spec" >"$work/big_random.toml"
    echo "rep,case,seconds,exit_code,written" >"$RES/big.csv"
    for rep in 1 2 3; do
        dir="$work/big_out"; rm -rf "$dir"
        rc=0
        t0=$(now)
        "$plan" sweep "$work/big_invalid.toml" --out-dir "$dir" --jobs 2 2>"$work/big_invalid.err" || rc=$?
        t1=$(now)
        written=no; [ -e "$dir" ] && written=yes
        echo "$rep,invalid_last_exit2,$(echo "$t1 - $t0" | bc -l),$rc,$written" >>"$RES/big.csv"
        rc=0
        t0=$(now)
        "$plan" sweep "$work/big_zip_invalid.toml" --out-dir "$dir" --jobs 2 2>"$work/big_zip_invalid.err" || rc=$?
        t1=$(now)
        written=no; [ -e "$dir" ] && written=yes
        echo "$rep,zip6_invalid_last_exit2,$(echo "$t1 - $t0" | bc -l),$rc,$written" >>"$RES/big.csv"
        rm -rf "$dir"
        t0=$(now)
        "$plan" sweep "$work/big_random.toml" --out-dir "$dir" --jobs 2 -q &
        pid=$!
        # The journal's first line is its header; the first point's record is line 2.
        until [ -f "$dir/journal" ] && [ "$(wc -l <"$dir/journal")" -ge 2 ]; do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.01
        done
        t1=$(now)
        kill -TERM "$pid" 2>/dev/null || true
        rc=0; wait "$pid" || rc=$?
        echo "$rep,random_first_record,$(echo "$t1 - $t0" | bc -l),$rc,journal" >>"$RES/big.csv"
        rm -rf "$dir"
    done
    # The messages as printed, with the machine's paths shown as ROOT (the repository) and WORK.
    { head -c 1500 "$work/big_invalid.err"; echo; head -c 1500 "$work/big_zip_invalid.err"; } |
        sed -e "s#$work#WORK#g" -e "s#$root#ROOT#g" >"$RES/big_invalid_stderr.txt"
    # The time to the first record holds, beyond expansion and validation, the journal's creation,
    # two worker starts (each loads the spec and the base config again) and one solve.
    python3 - "$RES/big.csv" >"$RES/big.md" <<'EOF'
import csv, statistics as st, sys
rows = list(csv.DictReader(open(sys.argv[1])))
for case, what in (("invalid_last_exit2", "100 000-point 1-D grid (1 key), last point invalid: start to exit 2 (nothing written)"),
                   ("zip6_invalid_last_exit2", "100 000-point [zip] of 6 keys, last point invalid: start to exit 2 (nothing written)"),
                   ("random_first_record", "100 000-point random spec (6 keys): start to the journal's first point record")):
    xs = [float(r["seconds"]) for r in rows if r["case"] == case]
    codes = sorted({r["exit_code"] for r in rows if r["case"] == case})
    written = sorted({r["written"] for r in rows if r["case"] == case})
    print(f"- {what}: median **{st.median(xs):.2f} s** (runs: {', '.join(f'{x:.2f}' for x in xs)}; exit codes {', '.join(codes)}; out-dir written: {', '.join(written)}).")
EOF
    cat "$RES/big.md" >&2
    note "big end"
fi
