#!/usr/bin/env bash
# .ci/slurm.sh: runs examples/slurm/sweep.sbatch on a REAL single-node Slurm cluster (Debian 12's
# munge + slurmctld + slurmd, started here as root without systemd) and checks that the merged
# array run equals a one-machine `plan sweep` of the same spec.
#
#   bash .ci/slurm.sh [--ci] [--stand-in]
#
# 1. installs munge, slurm-client, slurmctld, slurmd where missing (apt-get, no recommends; a
#    /usr/sbin/policy-rc.d exiting 101 keeps the package scripts from starting services: created
#    for the install only, and only if there was none);
# 2. writes every piece of state (munge key and socket, slurm.conf, spool, logs, pid files) into a
#    fresh directory under target/ and points SLURM_CONF at it, so an existing /etc/slurm is never
#    read or touched; the ports are free ones picked here;
# 3. starts munged, slurmctld and slurmd, waits for the node to be idle;
# 4. submits `sbatch --parsable --wait --array=0-3%3 examples/slurm/sweep.sbatch SPEC DIR` on the
#    200-point spec examples/slurm/grid_200.toml and cancels task 3 before it starts (scancel),
#    with the merge as docs/sweeps.md shows it, a job depending on the array (afterok,
#    merge.sbatch): the cancelled task gets the merge job cancelled, and `plan sweep --merge`
#    exits 5 naming shard 3; the task is rerun (`sweep.sbatch SPEC DIR --shard 3/4 --resume`,
#    its output file named plan-sweep-JOBID.out) and merge.sbatch runs afterok on the rerun;
# 5. runs the same spec with `plan sweep` outside Slurm and compares: results.csv without its
#    solve_seconds column must be identical, and the trajectories directories byte-identical;
# 6. faults: a 320-point spec where every other point cannot converge (solver.max_iter = 3) as a
#    2-task array; one worker of task 0 is SIGKILLed mid-sweep (as the OOM killer would) and its
#    point goes to a new worker; both tasks exit 0, the afterok merge.sbatch exits 0 with
#    results.csv (160 unconverged rows), an analysis job afterok on the merge runs, and the
#    results equal a one-machine run's;
# 7. stops the daemons by their recorded pids (trap EXIT) and removes the state directory
#    (kept on failure or with PLAN_SLURM_KEEP=1, its path printed, so the logs can be read).
#
# --stand-in replaces step 4-5 with a stand-in array job (each task writes its array variables to
# a file, checked here): it proves the cluster without needing `plan sweep`.
# Where Slurm cannot be had (not root, no apt-get, the install fails), it prints
# `skipped: .ci/slurm.sh (reason)` and exits 0, or 1 with --ci (.ci/run passes it: CI must run it).
# The wall time of every phase is printed.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

ci=0
stand_in=0
for arg in "$@"; do
    case "$arg" in
        --ci) ci=1 ;;
        --stand-in) stand_in=1 ;;
        *) echo ".ci/slurm.sh: unknown argument '$arg' (use --ci, --stand-in)" >&2; exit 2 ;;
    esac
done

skip() {
    echo "skipped: .ci/slurm.sh ($*)" >&2
    if [ "$ci" -eq 1 ]; then
        echo ".ci/slurm.sh: CI must run the Slurm stage; failing" >&2
        exit 1
    fi
    exit 0
}
now() { date +%s.%N; }
t_start=$(now)
t_phase=$t_start
phase() { # phase NAME: prints the wall time since the previous phase mark
    local t
    t=$(now)
    printf '.ci/slurm.sh: %-44s %7.2f s\n' "$1" "$(awk "BEGIN{print $t - $t_phase}")"
    t_phase=$t
}
die() { echo ".ci/slurm.sh: FAILED: $*" >&2; exit 1; }

# ---- 1. packages ---------------------------------------------------------------------------------
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
        exec sudo -n --preserve-env=PATH,CARGO_HOME,RUSTUP_HOME,PLAN_SLURM_KEEP bash "$0" "$@"
    fi
    skip "needs root (or passwordless sudo) to install Slurm and run slurmd and munged"
fi
need_install=0
for tool in munged mungekey slurmctld slurmd sbatch squeue scontrol sinfo; do
    command -v "$tool" >/dev/null 2>&1 || need_install=1
done
if [ "$need_install" -eq 1 ]; then
    command -v apt-get >/dev/null 2>&1 || skip "Slurm is not installed and apt-get is unavailable"
    created_policy=0
    if [ ! -e /usr/sbin/policy-rc.d ]; then
        printf '#!/bin/sh\n# created by .ci/slurm.sh for one install: no service starts\nexit 101\n' \
            >/usr/sbin/policy-rc.d
        chmod 0755 /usr/sbin/policy-rc.d
        created_policy=1
    fi
    export DEBIAN_FRONTEND=noninteractive
    install_ok=1
    apt-get install -y -qq --no-install-recommends munge slurm-client slurmctld slurmd >/dev/null ||
        { apt-get update -qq && apt-get install -y -qq --no-install-recommends \
            munge slurm-client slurmctld slurmd >/dev/null; } || install_ok=0
    [ "$created_policy" -eq 1 ] && rm -f /usr/sbin/policy-rc.d
    [ "$install_ok" -eq 1 ] || skip "apt-get install munge slurm-client slurmctld slurmd failed"
    phase "install munge slurm-client slurmctld slurmd"
else
    echo ".ci/slurm.sh: munge and Slurm already installed"
fi
slurm_version=$(slurmd -V)

# the release binary of this checkout, built before any daemon starts where it is missing or
# stale (a no-op after stage 2 of .ci/run)
if [ "$stand_in" -eq 0 ]; then
    plan_bin="$repo/target/release/plan"
    if command -v cargo >/dev/null 2>&1; then
        cargo build --release --quiet || die "cargo build --release failed"
        phase "cargo build --release"
    fi
    [ -x "$plan_bin" ] || die "no $plan_bin and no cargo to build it"
    "$plan_bin" sweep --help >/dev/null 2>&1 || die "$plan_bin has no 'sweep' subcommand"
    export PLAN="$plan_bin"
fi

# ---- 2. state directory and configuration --------------------------------------------------------
mkdir -p target
state=$(mktemp -d "$repo/target/slurm-ci.XXXXXX")
chmod 0755 "$state"
mkdir -p "$state"/{spool/ctld,spool/d,log,run,jobs}
chmod 0755 "$state"/{spool,spool/ctld,spool/d,log,run,jobs}
# munged runs as the munge user, who cannot reach a checkout inside a 0700 directory (root's home,
# `mktemp -d`): its key, socket, log and pid file live in a directory of their own under /tmp,
# linked into the state directory as munge/ and removed with it.
munge_dir=$(mktemp -d "${TMPDIR:-/tmp}/plan-slurm-munge.XXXXXX")
chmod 0755 "$munge_dir"
ln -s "$munge_dir" "$state/munge"
jobs_submitted=()
waiters=() # the background `sbatch --wait` processes started here
ok=0

# stop PIDFILE...: SIGTERM to the daemons whose pid files are given, together; SIGKILL to any
# still there after 10 s.
stop() {
    local pidfile pid pids=()
    for pidfile in "$@"; do
        [ -s "$pidfile" ] || continue
        pid=$(cat "$pidfile")
        if [ -z "$pid" ] || ! kill -0 "$pid" 2>/dev/null; then
            continue
        fi
        kill -TERM "$pid" 2>/dev/null && pids+=("$pid")
    done
    for pid in "${pids[@]}"; do
        for _ in $(seq 100); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
        if kill -0 "$pid" 2>/dev/null; then
            echo ".ci/slurm.sh: pid $pid (from $*) ignored SIGTERM for 10 s; SIGKILL" >&2
            kill -KILL "$pid" 2>/dev/null
        fi
    done
}

teardown() {
    local status=$?
    set +e
    if [ ${#jobs_submitted[@]} -gt 0 ] && [ -f "$state/slurm.conf" ]; then
        scancel "${jobs_submitted[@]}" 2>/dev/null
    fi
    # a background `sbatch --wait` would poll the stopped slurmctld forever
    local waiter
    for waiter in "${waiters[@]}"; do
        kill -TERM "$waiter" 2>/dev/null && wait "$waiter" 2>/dev/null
    done
    t_phase=$(now)
    # the Slurm daemons first, while munged can still sign their last messages
    stop "$state/run/slurmd.pid" "$state/run/slurmctld.pid"
    stop "$munge_dir/munged.pid"
    phase "daemons stopped"
    if [ "$ok" -eq 1 ] && [ "$status" -eq 0 ] && [ -z "${PLAN_SLURM_KEEP:-}" ]; then
        rm -rf "$state" "$munge_dir"
    elif [ "$ok" -eq 1 ] && [ "$status" -eq 0 ]; then
        echo ".ci/slurm.sh: state, logs and job outputs kept in $state (PLAN_SLURM_KEEP)"
    else
        echo ".ci/slurm.sh: state, logs and job outputs kept in $state" >&2
        for log in "$state"/log/*.log "$state"/munge/*.log; do
            [ -s "$log" ] || continue
            echo "---- last lines of $log" >&2
            tail -n 15 "$log" >&2
        done
    fi
    exit "$status"
}
trap teardown EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
pick_port() { # a port nobody listens on, distinct from $1
    local p
    for _ in $(seq 200); do
        p=$((20000 + RANDOM % 40000))
        [ "$p" != "${1:-}" ] && port_free "$p" && { echo "$p"; return; }
    done
    die "no free TCP port found for Slurm"
}
ctld_port=$(pick_port)
slurmd_port=$(pick_port "$ctld_port")

# munge: key 0600 owned by munge, 0755 directories; munged runs as the munge user on a private socket.
id munge >/dev/null 2>&1 || die "the munge package did not create the munge user"
key="$munge_dir/munge.key"
socket="$munge_dir/munge.socket"
mungekey --create --keyfile="$key" --force
chown -R munge:munge "$munge_dir"
chmod 0600 "$key"
chmod 0755 "$munge_dir"

host=$(hostname -s)
# slurmd -C prints this machine's node line (CPUs, sockets, cores, threads, memory); keep its first line.
node_line=$(SLURM_CONF=/dev/null slurmd -C 2>/dev/null | head -n 1)
case "$node_line" in
    NodeName=*) ;;
    *) die "slurmd -C printed no node line: '$node_line'" ;;
esac
node_name=${node_line%% *}
node_name=${node_name#NodeName=}
cat >"$state/slurm.conf" <<EOF
# Written by .ci/slurm.sh for one run ($slurm_version); every path is inside $state.
ClusterName=plan-ci
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$state/spool/ctld
SlurmdSpoolDir=$state/spool/d
SlurmctldPidFile=$state/run/slurmctld.pid
SlurmdPidFile=$state/run/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
# sbatch --wait polls with growing delays (2, 8, 32 s) unless MinJobAge <= 5.
MinJobAge=5
# the next wave of array tasks starts ~1 s after a task ends; a failed array task cancels the
# merge job waiting on it (afterok can then never be satisfied).
SchedulerParameters=batch_sched_delay=0
DependencyParameters=kill_invalid_depend
$node_line NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=ci Nodes=$node_name Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$state/slurm.conf"
phase "state directory and slurm.conf"

# ---- 3. daemons ----------------------------------------------------------------------------------
runuser -u munge -- munged --socket="$socket" --key-file="$key" \
    --pid-file="$munge_dir/munged.pid" --log-file="$munge_dir/munged.log" \
    --seed-file="$munge_dir/munged.seed" ||
    die "munged did not start (see $munge_dir/munged.log)"
# slurmctld and slurmd daemonise and write their pid files (SlurmctldPidFile, SlurmdPidFile).
slurmctld -i || die "slurmctld did not start (see $state/log/slurmctld.log)"
slurmd || die "slurmd did not start (see $state/log/slurmd.log)"
for _ in $(seq 300); do
    node_state=$(sinfo --noheader --nodes="$node_name" --format=%t 2>/dev/null || true)
    [ "$node_state" = idle ] && break
    sleep 0.1
done
[ "$node_state" = idle ] || die "node $node_name is '${node_state:-unreachable}', not idle, after 30 s"
for pidfile in "$state/run/slurmd.pid" "$state/run/slurmctld.pid" "$munge_dir/munged.pid"; do
    [ -s "$pidfile" ] || die "no pid file $pidfile"
done
phase "munged, slurmctld, slurmd up; node idle"
echo ".ci/slurm.sh: $slurm_version, node: $node_line" | cut -c1-160

# submit_wait NAME ARGS...: `sbatch --parsable --wait ARGS` in the background; sets job_id (also
# recorded for teardown's scancel) and waiter (the pid whose exit status is sbatch's).
submit_wait() {
    local name=$1
    shift
    sbatch --parsable --wait "$@" >"$state/jobs/$name.id" &
    waiter=$!
    waiters+=("$waiter")
    for _ in $(seq 200); do
        [ -s "$state/jobs/$name.id" ] && break
        kill -0 "$waiter" 2>/dev/null || break
        sleep 0.05
    done
    job_id=$(cut -d';' -f1 "$state/jobs/$name.id")
    [ -n "$job_id" ] || die "sbatch printed no job id for the $name job (sbatch --parsable --wait $*)"
    jobs_submitted+=("$job_id")
}

# ---- 4a. stand-in: prove the array machinery -----------------------------------------------------
if [ "$stand_in" -eq 1 ]; then
    out="$state/jobs/stand-in"
    mkdir -p "$out"
    cat >"$state/jobs/stand-in.sbatch" <<'EOF'
#!/usr/bin/env bash
#SBATCH --job-name=stand-in
#SBATCH --cpus-per-task=1
set -euo pipefail
echo "$SLURM_ARRAY_TASK_ID $SLURM_ARRAY_TASK_MIN $SLURM_ARRAY_TASK_COUNT $SLURM_ARRAY_JOB_ID" \
    >"$1/$SLURM_ARRAY_TASK_ID.txt"
EOF
    sbatch --wait --quiet --array=0-3 --output="$state/jobs/stand-in-%A_%a.out" \
        "$state/jobs/stand-in.sbatch" "$out" || die "the stand-in array job failed"
    phase "stand-in array (4 tasks, sbatch --wait)"
    for i in 0 1 2 3; do
        read -r id min count _ <"$out/$i.txt" || die "task $i wrote no $out/$i.txt"
        [ "$id $min $count" = "$i 0 4" ] || die "task $i saw ID MIN COUNT = '$id $min $count', not '$i 0 4'"
    done
    [ "$(find "$out" -type f | wc -l)" -eq 4 ] || die "the stand-in wrote $(ls "$out") (4 files expected)"
    # a failing task makes `sbatch --wait` exit with its code, and cancels a job depending on it
    # with afterok (whose own `sbatch --wait` then exits 0: its outputs are what tells)
    printf '#!/bin/sh\nsleep 1\nexit 3\n' >"$state/jobs/fail.sbatch"
    submit_wait fail --array=0-1 --output=/dev/null "$state/jobs/fail.sbatch"
    fail_waiter=$waiter
    submit_wait dependant --dependency="afterok:$job_id" --output=/dev/null \
        --wrap "touch $state/jobs/dependant-ran"
    dependant_waiter=$waiter
    code=0
    wait "$fail_waiter" || code=$?
    [ "$code" -eq 3 ] || die "sbatch --wait on an array whose tasks exit 3 exited $code, not 3"
    code=0
    wait "$dependant_waiter" || code=$?
    [ ! -e "$state/jobs/dependant-ran" ] || die "a job depending (afterok) on a failed array ran"
    echo ".ci/slurm.sh: the afterok dependant of a failed array was cancelled (its sbatch --wait exited $code)"
    phase "failing array cancels its afterok dependant"
    ok=1
    printf '.ci/slurm.sh: stand-in passed; total %.2f s\n' "$(awk "BEGIN{print $(now) - $t_start}")"
    exit 0
fi

# ---- 4b. the example array script on the 200-point spec, merge as a dependent job ---------------
spec="$repo/examples/slurm/grid_200.toml"
[ -f "$spec" ] || die "no spec $spec"
slurm_dir="$state/slurm-run"
local_dir="$state/local-run"

cd "$state/jobs" # the jobs' working directory: their output files land here
# At most 3 tasks at once (%3): task 3 waits, and is cancelled before it starts, as a user's
# scancel would leave it.
submit_wait array --array=0-3%3 --cpus-per-task=1 "$repo/examples/slurm/sweep.sbatch" "$spec" "$slurm_dir"
array=$job_id
array_waiter=$waiter
scancel "${array}_3" || die "scancel ${array}_3 failed"
submit_wait merge --dependency="afterok:$array" "$repo/examples/slurm/merge.sbatch" "$spec" "$slurm_dir"
merge_waiter=$waiter
code=0
wait "$array_waiter" || code=$?
for i in 0 1 2; do
    [ -f "$slurm_dir/shards/$i.json" ] || die "array task $i did not finish its shard (sbatch --wait exited $code)"
done
[ ! -e "$slurm_dir/shards/3.journal" ] || die "the cancelled task 3 ran"
phase "sweep.sbatch as a 4-task array, task 3 cancelled"
wait "$merge_waiter" || true
[ ! -e "$slurm_dir/results.csv" ] || die "the merge job ran although task 3 was cancelled"
code=0
"$plan_bin" sweep "$spec" --out-dir "$slurm_dir" --merge 2>"$state/jobs/merge-early.err" || code=$?
[ "$code" -eq 5 ] || die "plan sweep --merge with shard 3 cancelled exited $code, not 5: $(cat "$state/jobs/merge-early.err")"
grep -q "1 of 4 shards are missing or unfinished.*: 3 (none started)" "$state/jobs/merge-early.err" ||
    die "--merge did not name shard 3: $(cat "$state/jobs/merge-early.err")"
grep -q -- "--shard 3/4 --resume" "$state/jobs/merge-early.err" || die "--merge did not say how to resume shard 3"
echo ".ci/slurm.sh: task 3 cancelled: its afterok merge was cancelled; --merge exits 5 naming shard 3"
# the rerun of the cancelled task, as docs/sweeps.md says, and the merge after it
submit_wait rerun --cpus-per-task=1 "$repo/examples/slurm/sweep.sbatch" "$spec" "$slurm_dir" --shard 3/4 --resume
rerun=$job_id
rerun_waiter=$waiter
submit_wait merge2 --dependency="afterok:$rerun" "$repo/examples/slurm/merge.sbatch" "$spec" "$slurm_dir"
merge_waiter=$waiter
wait "$rerun_waiter" || die "the rerun of task 3 failed (sbatch --wait exited $?; outputs: $state/jobs)"
phase "task 3 rerun (--shard 3/4 --resume)"
wait "$merge_waiter" || die "the merge job failed (sbatch --wait exited $?; outputs: $state/jobs)"
phase "merge.sbatch (--dependency=afterok on the rerun)"
[ -f "plan-sweep-$rerun.out" ] || die "the rerun (not an array job) wrote no plan-sweep-$rerun.out: $(ls)"
if ls ./*_4294967294.out >/dev/null 2>&1; then
    die "an output file is named with Slurm's %a of a non-array job: $(ls)"
fi
cd "$repo"

for i in 0 1 2 3; do
    [ -f "$slurm_dir/shards/$i.csv" ] || die "array task $i wrote no $slurm_dir/shards/$i.csv"
    # (task 3 was cancelled before it started; its rerun wrote plan-sweep-RERUN.out)
    [ "$i" -eq 3 ] || [ -f "$state/jobs/plan-sweep-${array}_$i.out" ] ||
        die "no output file plan-sweep-${array}_$i.out for task $i"
done
[ -f "$slurm_dir/results.csv" ] || die "the merge wrote no $slurm_dir/results.csv"

env -u SLURM_ARRAY_TASK_ID -u SLURM_ARRAY_TASK_COUNT -u SLURM_ARRAY_TASK_MIN -u SLURM_ARRAY_JOB_ID \
    "$plan_bin" sweep "$spec" --out-dir "$local_dir" -q || {
    status=$?
    [ "$status" -eq 1 ] || die "the local plan sweep exited $status"
}
phase "the same spec locally (plan sweep)"

# results.csv without the solve_seconds column: fields split on commas outside double quotes.
drop_column() { # drop_column NAME FILE
    awk -v name="$1" '
        function split_csv(line, out,    n, i, c, q, f) {
            n = 0; q = 0; f = ""
            for (i = 1; i <= length(line); i++) {
                c = substr(line, i, 1)
                if (c == "\"") q = !q
                if (c == "," && !q) { out[++n] = f; f = "" } else f = f c
            }
            out[++n] = f
            return n
        }
        {
            n = split_csv($0, field)
            if (NR == 1) {
                for (i = 1; i <= n; i++) if (field[i] == name) drop = i
                if (!drop) { print "no column " name " in " FILENAME > "/dev/stderr"; exit 3 }
            }
            if (n != cols && NR > 1) { print FILENAME ":" NR ": " n " fields, header has " cols > "/dev/stderr"; exit 3 }
            if (NR == 1) cols = n
            line = ""
            for (i = 1; i <= n; i++) if (i != drop) line = line (line == "" ? "" : ",") field[i]
            print line
        }' "$2"
}
drop_column solve_seconds "$slurm_dir/results.csv" >"$state/slurm-results.csv" || die "cannot read $slurm_dir/results.csv"
drop_column solve_seconds "$local_dir/results.csv" >"$state/local-results.csv" || die "cannot read $local_dir/results.csv"
rows=$(($(wc -l <"$state/local-results.csv") - 1))
[ "$rows" -eq 200 ] || die "the local results.csv has $rows rows, not 200"
diff -u "$state/local-results.csv" "$state/slurm-results.csv" >"$state/results.diff" ||
    die "results.csv differs between Slurm (4 shards, merged) and one machine (solve_seconds aside):
$(head -n 40 "$state/results.diff")"
diff -r "$local_dir/trajectories" "$slurm_dir/trajectories" >"$state/trajectories.diff" ||
    die "the trajectories differ between Slurm and one machine:
$(head -n 20 "$state/trajectories.diff")"
trajectories=$(find "$local_dir/trajectories" -type f | wc -l)
[ "$trajectories" -gt 0 ] || die "the local run wrote no trajectories"
# negative control: the comparison sees one changed character (point 0's number)
awk -F, 'NR == 2 { sub(/[0-9],/, "x,") } { print }' "$slurm_dir/results.csv" >"$state/altered.csv"
drop_column solve_seconds "$state/altered.csv" >"$state/altered-results.csv"
if cmp -s "$state/local-results.csv" "$state/altered-results.csv"; then
    die "the comparison missed a changed digit in point 0's row (is drop_column broken?)"
fi
phase "compare results.csv and trajectories"

# ---- 6. faults: a killed worker retried, unconverged points through the afterok merge ----------
faults_spec="$state/faults.toml"
cat >"$faults_spec" <<EOF
# every other point has solver.max_iter = 3: it cannot converge (status max_iterations)
config = "$repo/configs/default.toml"
[grid]
"weights.obstacle" = [$(seq -s ', ' 100 10 490)]
"goal.position" = [[8, 5], [9, 6], [10, 7], [11, 8]]
"solver.max_iter" = [3, 1000]
EOF
faults_dir="$state/faults-run"
cd "$state/jobs"
submit_wait faults --array=0-1 --cpus-per-task=1 --output=faults-%A_%a.out \
    "$repo/examples/slurm/sweep.sbatch" "$faults_spec" "$faults_dir"
faults=$job_id
faults_waiter=$waiter
submit_wait faults-merge --dependency="afterok:$faults" --output=faults-merge-%j.out \
    "$repo/examples/slurm/merge.sbatch" "$faults_spec" "$faults_dir"
faults_merge=$job_id
faults_merge_waiter=$waiter
submit_wait analysis --dependency="afterok:$faults_merge" --output=/dev/null \
    --wrap "touch $state/jobs/analysis-ran"
analysis_waiter=$waiter
# SIGKILL one worker of task 0 once its shard has 20 records, as the OOM killer would: the worker
# is found by its command line (plan sweep FAULTS_SPEC --out-dir FAULTS_DIR --worker ...) and its
# environment (SLURM_ARRAY_TASK_ID=0), and killed by its pid.
killed=""
lines=0
for _ in $(seq 1200); do
    lines=0
    [ -f "$faults_dir/shards/0.journal" ] && lines=$(wc -l <"$faults_dir/shards/0.journal")
    if [ "$lines" -ge 21 ]; then
        for proc in /proc/[0-9]*; do
            cmd=$({ tr '\0' ' ' <"$proc/cmdline"; } 2>/dev/null) || continue
            case "$cmd" in
                *" sweep $faults_spec --out-dir $faults_dir --worker "*)
                    if [ -z "$killed" ] && { tr '\0' '\n' <"$proc/environ"; } 2>/dev/null | grep -qx 'SLURM_ARRAY_TASK_ID=0'; then
                        kill -KILL "${proc#/proc/}" 2>/dev/null && killed=${proc#/proc/}
                    fi
                    ;;
            esac
        done
        break
    fi
    sleep 0.05
done
[ -n "$killed" ] || die "found no worker of faults task 0 to kill (its journal had $lines lines)"
echo ".ci/slurm.sh: SIGKILLed worker $killed of faults task 0 mid-sweep"
wait "$faults_waiter" || die "the faults array failed (sbatch --wait exited $?; outputs: $state/jobs)"
phase "faults array (2 tasks, a worker SIGKILLed)"
wait "$faults_merge_waiter" || die "the faults merge job failed (sbatch --wait exited $?)"
wait "$analysis_waiter" || true
cd "$repo"
task0_out="$state/jobs/faults-${faults}_0.out"
grep -q "point [0-9]* goes to a new worker (attempt 2 of 3)" "$task0_out" ||
    die "task 0's output does not say the killed worker's point went to a new worker: $(tail -n 5 "$task0_out")"
grep -q "some points did not converge" "$task0_out" || die "task 0 did not report its unconverged points"
merge_out="$state/jobs/faults-merge-$faults_merge.out"
grep -q "exit 0 so the jobs that depend on the merge run" "$merge_out" ||
    die "merge.sbatch did not map the unconverged points to exit 0: $(cat "$merge_out")"
[ -e "$state/jobs/analysis-ran" ] || die "the analysis job (afterok on the merge) did not run"
unconverged=$(grep -c ',max_iterations,false,' "$faults_dir/results.csv" || true)
[ "$unconverged" -eq 160 ] || die "the merged faults results.csv has $unconverged max_iterations rows, not 160"
if grep -q worker_died "$faults_dir/results.csv"; then
    die "a worker_died row was merged as a result"
fi
env -u SLURM_ARRAY_TASK_ID -u SLURM_ARRAY_TASK_COUNT -u SLURM_ARRAY_TASK_MIN -u SLURM_ARRAY_JOB_ID \
    "$plan_bin" sweep "$faults_spec" --out-dir "$state/faults-local" -q || {
    status=$?
    [ "$status" -eq 1 ] || die "the local faults sweep exited $status, not 1"
}
drop_column solve_seconds "$faults_dir/results.csv" >"$state/faults-slurm.csv"
drop_column solve_seconds "$state/faults-local/results.csv" >"$state/faults-local.csv"
diff -u "$state/faults-local.csv" "$state/faults-slurm.csv" >"$state/faults.diff" ||
    die "the faults results differ between Slurm (a worker killed) and one machine:
$(head -n 20 "$state/faults.diff")"
diff -r "$state/faults-local/trajectories" "$faults_dir/trajectories" >/dev/null ||
    die "the faults trajectories differ between Slurm and one machine"
echo ".ci/slurm.sh: faults: the killed worker's point went to a new worker, 160 unconverged points merged" \
    "(merge exit 0), the afterok analysis job ran, results equal one machine"
phase "faults: merge, analysis job, compare"
ok=1
printf '.ci/slurm.sh: passed: 200 points, 4 array tasks (one cancelled, rerun) + merge on Slurm equal one machine (%s rows, %s trajectories); faults passed; total %.2f s\n' \
    "$rows" "$trajectories" "$(awk "BEGIN{print $(now) - $t_start}")"
