#!/usr/bin/env bash
# examples/slurm/merge.sbatch: merges the shards an examples/slurm/sweep.sbatch array wrote.
#
#   jobid=$(sbatch --parsable --array=0-K examples/slurm/sweep.sbatch SPEC.toml DIR)
#   sbatch --dependency=afterok:${jobid%%;*} examples/slurm/merge.sbatch SPEC.toml DIR
#
# runs `plan sweep SPEC --out-dir DIR --merge` once every array task has succeeded: it writes
# DIR/results.csv (and DIR/sweep.json), identical to a one-machine `plan sweep` of SPEC but for
# the solve_seconds column, or exits 2 naming the shards that are missing. If a task failed,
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
plan=${PLAN:-plan}
if ! command -v "$plan" >/dev/null 2>&1; then
    echo "merge.sbatch: '$plan' not found; put plan on PATH or set PLAN=/path/to/plan" >&2
    exit 2
fi
exec "$plan" sweep "$1" --out-dir "$2" --merge
