#!/usr/bin/env bash
# examples/slurm/sweep.sbatch: one `plan sweep` shard per Slurm array task.
#
#   sbatch --array=0-K examples/slurm/sweep.sbatch SPEC.toml DIR [PLAN SWEEP OPTIONS...]
#
# Task I of an array of N tasks runs `plan sweep SPEC --out-dir DIR`; plan reads its shard I/N
# from SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT and writes
# DIR/shards/I.csv, DIR/shards/I.json and its points' trajectories in DIR/trajectories/. Any
# --array=A-B works (also with a %M limit on how many run at once); the shards are numbered from
# 0 whatever A is. Options after DIR go to plan sweep (e.g. --no-trajectories,
# --warm-start neighbour, --resume). Then merge the shards into DIR/results.csv, as a job that
# starts when every task has succeeded (examples/slurm/merge.sbatch):
#
#   jobid=$(sbatch --parsable --array=0-K examples/slurm/sweep.sbatch SPEC.toml DIR)
#   sbatch --dependency=afterok:${jobid%%;*} examples/slurm/merge.sbatch SPEC.toml DIR
#
# Submitted without --array, the one job solves every point and writes DIR/results.csv itself.
# A task Slurm requeues (preemption, node failure, scontrol requeue; SLURM_RESTART_COUNT > 0)
# continues its shard's journal with --resume instead of being refused. To redo one failed task
# I of N, submit it without --array and name its shard (an array of one task would be shard 0/1):
#   sbatch examples/slurm/sweep.sbatch SPEC.toml DIR --shard I/N --resume
#
# plan is taken from PATH, or from $PLAN if set (sbatch hands the submitting shell's environment
# to the job: `PLAN=$PWD/target/release/plan sbatch ...`). SPEC and DIR should be absolute paths
# or relative to the directory sbatch is called from (the job's working directory); DIR must be
# on a file system every node sees.
#
# Exit status: plan sweep's, except that 1 (every point solved and recorded, some did not
# converge; see the status column) becomes 0 with a note in the output file, so that a sweep with
# failing points is still merged by the afterok job; the merge reports them. 2 is a bad spec or
# option (or plan cannot start: see "site set-up" below), 5 a task whose worker processes died
# three times on some point (a crash, the OOM killer: no result; rerun the task with --resume,
# with more --mem-per-cpu if it was the OOM killer), 130/143 an interrupted task (rerun it with
# --resume). Only 0 lets the afterok merge run.
#
# Site set-up: what your cluster needs before plan runs (environment modules, the shared
# libraries plan links: liblapack, libblas, libgfortran, libscotch/libesmumps where MUMPS uses
# them) goes in a file named by PLAN_SETUP, sourced by this script before plan starts, e.g.
#   PLAN_SETUP=$HOME/plan-setup.sh sbatch --array=0-31 examples/slurm/sweep.sbatch SPEC DIR
# with plan-setup.sh holding lines such as
#   module load gcc/12 openblas
#   export LD_LIBRARY_PATH=$HOME/ipopt/lib:${LD_LIBRARY_PATH:-}
# (or edit the marked block below). The script checks that plan starts before solving anything.
#
# The defaults below are overridden by the same options on the sbatch command line
# (`sbatch --cpus-per-task=8 --time=4:00:00 --array=0-31 ...`):
#   --job-name       plan-sweep, as squeue shows it
#   --output         plan-sweep-<array job id>_<task index>.out in the submission directory; a
#                    job submitted without --array renames its file to plan-sweep-<job id>.out
#                    (Slurm's %a of a non-array job would be 4294967294)
#   --cpus-per-task  2 cores per task, one plan worker process per core (--jobs below)
#   --time           one hour per task; a point takes milliseconds to seconds, size K to fit
#   --mem-per-cpu    1 GiB per worker is ample for N up to a few thousand
# Most clusters also want --partition, --account and often --qos (your site's names): add them
# here as #SBATCH lines or on the sbatch command line. docs/sweeps.md's "On a cluster" section says
# how to size --time and memory from a test task.
#SBATCH --job-name=plan-sweep
#SBATCH --output=plan-sweep-%A_%a.out
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --mem-per-cpu=1G
set -euo pipefail

# A job submitted without --array: its output file is plan-sweep-JOBID_4294967294.out (Slurm's
# %a of a non-array job); give it its job's name instead (the open file keeps being written).
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ] && out=$(readlink /proc/$$/fd/1 2>/dev/null); then
    case "$out" in
        *_4294967294.out) mv -n "$out" "${out%_4294967294.out}.out" 2>/dev/null &&
            echo "sweep.sbatch: not an array task: output file renamed to ${out%_4294967294.out}.out" ;;
    esac
fi

if [ $# -lt 2 ]; then
    echo "sweep.sbatch: missing arguments; usage: sbatch --array=0-K examples/slurm/sweep.sbatch SPEC.toml DIR [PLAN SWEEP OPTIONS...]" >&2
    exit 2
fi
spec=$1
dir=$2
shift 2
if [ ! -f "$spec" ]; then
    echo "sweep.sbatch: SPEC '$spec' is not a file (working directory $PWD)" >&2
    exit 2
fi

# ---- site set-up: modules, shared libraries (PLAN_SETUP, or edit here) ----
if [ -n "${PLAN_SETUP:-}" ]; then
    if [ ! -f "$PLAN_SETUP" ]; then
        echo "sweep.sbatch: PLAN_SETUP='$PLAN_SETUP' is not a file" >&2
        exit 2
    fi
    set +u # module scripts read unset variables
    # shellcheck source=/dev/null
    source "$PLAN_SETUP"
    set -u
fi
# module load gcc/12 openblas
# export LD_LIBRARY_PATH=$HOME/ipopt/lib:${LD_LIBRARY_PATH:-}
# ---- end of site set-up ----

plan=${PLAN:-plan}
if ! command -v "$plan" >/dev/null 2>&1; then
    echo "sweep.sbatch: '$plan' not found; put plan on PATH or set PLAN=/path/to/plan" >&2
    exit 2
fi
if ! version=$("$plan" --version 2>&1); then
    echo "sweep.sbatch: '$plan' does not start on $(hostname): $version" >&2
    echo "sweep.sbatch: load what it needs in the site set-up (PLAN_SETUP=FILE: module load ..., LD_LIBRARY_PATH)" >&2
    exit 2
fi

# one worker process per core Slurm gave this task (plan's default, the machine's core count,
# would oversubscribe a shared node), unless the options name --jobs themselves
jobs=${SLURM_CPUS_PER_TASK:-1}
jobs_option=(--jobs "$jobs")
explicit_shard=0
resume_option=()
[ "${SLURM_RESTART_COUNT:-0}" -gt 0 ] && resume_option=(--resume) # requeued: continue the journal
for arg in "$@"; do
    case "$arg" in
        --jobs | --jobs=*) jobs_option=() jobs="as given" ;;
        --shard | --shard=*) explicit_shard=1 ;;
        --resume) resume_option=() ;;
    esac
done
if [ -n "${SLURM_ARRAY_TASK_ID:-}" ] && [ "$explicit_shard" -eq 0 ]; then
    # plan takes shard ID - MIN of COUNT (and refuses an ID outside MIN .. MIN + COUNT): a range
    # with a step (--array=0-6:2) would leave shards unsolved
    if [ "${SLURM_ARRAY_TASK_STEP:-1}" != 1 ]; then
        echo "sweep.sbatch: --array must be a contiguous range A-B (optionally %M), not one with step" \
            "$SLURM_ARRAY_TASK_STEP" >&2
        exit 2
    fi
    echo "sweep.sbatch: array job ${SLURM_ARRAY_JOB_ID:-?} task $SLURM_ARRAY_TASK_ID" \
        "(shard $((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))/${SLURM_ARRAY_TASK_COUNT:-?})" \
        "on $(hostname), $jobs workers"
elif [ "$explicit_shard" -eq 1 ]; then
    echo "sweep.sbatch: job ${SLURM_JOB_ID:-?} solves the --shard given on $(hostname), $jobs workers"
else
    echo "sweep.sbatch: not an array task: job ${SLURM_JOB_ID:-?} solves every point on $(hostname), $jobs workers"
fi

status=0
"$plan" sweep "$spec" --out-dir "$dir" "${jobs_option[@]}" "${resume_option[@]}" "$@" || status=$?
# 1 means "finished, some points failed" only once the unit's summary is published.
if [ -n "${SLURM_ARRAY_TASK_ID:-}" ] && [ "$explicit_shard" -eq 0 ]; then
    summary="$dir/shards/$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0})).json"
else
    summary=""
fi
if [ "$status" -eq 1 ] && { [ -z "$summary" ] || [ -f "$summary" ]; }; then
    echo "sweep.sbatch: some points did not converge (recorded with their status); exit 0 so the merge runs"
    status=0
elif [ "$status" -eq 5 ]; then
    echo "sweep.sbatch: unfinished: worker processes died on some points (see above); no merge until this" \
        "task is rerun with --resume (sbatch examples/slurm/sweep.sbatch SPEC DIR --shard I/N --resume)" >&2
fi
exit "$status"
