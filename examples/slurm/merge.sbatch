#!/usr/bin/env bash
# examples/slurm/merge.sbatch: merges the shards an examples/slurm/sweep.sbatch array wrote.
#
#   jobid=$(sbatch --parsable --array=0-K examples/slurm/sweep.sbatch SPEC.toml DIR)
#   sbatch --dependency=afterok:${jobid%%;*} examples/slurm/merge.sbatch SPEC.toml DIR
#
# runs `plan sweep SPEC --out-dir DIR --merge` once every array task has succeeded: it writes
# DIR/results.csv (and DIR/sweep.json), identical to a one-machine `plan sweep` of SPEC but for
# the solve_seconds column.
# Exit status: 0 when results.csv is written, also when some points did not converge (plan's 1:
# a note says so; the status and exit_code columns say which), so an afterok analysis job runs;
# 5 when shards are missing or unfinished (named in the output; nothing written: rerun them with
# --resume, then this script); 2 for a bad spec, a changed trajectory or a shard of another
# sweep. PLAN_SETUP=FILE is sourced first, as in sweep.sbatch (modules, LD_LIBRARY_PATH). If a task failed,
# afterok can never be met and Slurm leaves this job pending (reason DependencyNeverSatisfied;
# cancelled instead where DependencyParameters=kill_invalid_depend): rerun the failed task I of N
# (`sbatch examples/slurm/sweep.sbatch SPEC.toml DIR --shard I/N --resume`), then this script.
# The same without a script: sbatch --dependency=afterok:JOBID --wrap 'plan sweep SPEC --out-dir DIR --merge'
# plan is taken from PATH, or from $PLAN if set.
#SBATCH --job-name=plan-sweep-merge
#SBATCH --output=plan-sweep-merge-%j.out
#SBATCH --cpus-per-task=1
#SBATCH --time=00:15:00
set -euo pipefail

if [ $# -lt 2 ]; then
    echo "merge.sbatch: missing arguments; usage: sbatch --dependency=afterok:JOBID examples/slurm/merge.sbatch SPEC.toml DIR" >&2
    exit 2
fi
# ---- site set-up: modules, shared libraries (PLAN_SETUP, or edit here) ----
if [ -n "${PLAN_SETUP:-}" ]; then
    if [ ! -f "$PLAN_SETUP" ]; then
        echo "merge.sbatch: PLAN_SETUP='$PLAN_SETUP' is not a file" >&2
        exit 2
    fi
    set +u # module scripts read unset variables
    # shellcheck source=/dev/null
    source "$PLAN_SETUP"
    set -u
fi
# ---- end of site set-up ----
plan=${PLAN:-plan}
if ! command -v "$plan" >/dev/null 2>&1; then
    echo "merge.sbatch: '$plan' not found; put plan on PATH or set PLAN=/path/to/plan" >&2
    exit 2
fi
status=0
"$plan" sweep "$1" --out-dir "$2" --merge || status=$?
if [ "$status" -eq 1 ] && [ -f "$2/results.csv" ]; then
    echo "merge.sbatch: $2/results.csv is written; some points did not converge (see its status and" \
        "exit_code columns); exit 0 so the jobs that depend on the merge run"
    status=0
fi
exit "$status"
