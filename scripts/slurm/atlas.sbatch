#!/bin/bash
# One shard of a lunar-dust atlas, as one task of a Slurm job array: task K of an array of N
# tasks runs the pending cases i of the plan with i % N == K (`lunar-dust atlas run --shard K/N`),
# each finished case written atomically to PLAN_DIR/cases/<id>.json. A task that is rerun
# (or a resubmitted array) resumes: cases already written are skipped.
#
# Usage, for a plan made by `lunar-dust atlas plan --config LANDING.yaml --grid GRID.yaml
# --out PLAN_DIR`, on N tasks of C CPUs each (the array must be exactly 0..N-1):
#
#   sbatch --array=0-$((N-1)) --cpus-per-task=C scripts/slurm/atlas.sbatch PLAN_DIR
#
# then, once every task has succeeded, the merge (scripts/slurm/atlas-merge.sbatch), or both at
# once with the dependency set: scripts/slurm/submit_atlas.sh PLAN_DIR N OUT_FILE.
#
# Environment: LUNAR_DUST, the program to run (default: `lunar-dust` on PATH); sbatch's default
# --export=ALL hands the submitter's environment to the tasks. PLAN_DIR and the bed cache (the
# landing config's cache_dir, or $LUNAR_DUST_CACHE) must be on a filesystem that every node
# sees. See scripts/slurm/README.md.
#
#SBATCH --job-name=atlas
#SBATCH --output=atlas-%A_%a.out
set -euo pipefail

if [[ $# -ne 1 ]]; then
    echo "usage: sbatch --array=0-\$((N-1)) $0 PLAN_DIR" >&2
    exit 2
fi
plan_dir=$1

if [[ -z ${SLURM_ARRAY_TASK_ID:-} || -z ${SLURM_ARRAY_TASK_COUNT:-} ]]; then
    echo "atlas.sbatch: not a task of a job array: submit with sbatch --array=0-\$((N-1))" >&2
    exit 2
fi
# --shard K/N covers the plan only if the tasks are exactly 0, 1, ..., N-1 (a step or a list
# such as --array=0-9:2 or --array=1-4 would leave some shards unrun). A throttle (%M) is fine.
if [[ ${SLURM_ARRAY_TASK_MIN:-0} -ne 0 ||
    ${SLURM_ARRAY_TASK_MAX:-} -ne $((SLURM_ARRAY_TASK_COUNT - 1)) ]]; then
    echo "atlas.sbatch: the array must be 0-$((SLURM_ARRAY_TASK_COUNT - 1))" \
        "(got ${SLURM_ARRAY_TASK_COUNT} tasks from ${SLURM_ARRAY_TASK_MIN:-?}" \
        "to ${SLURM_ARRAY_TASK_MAX:-?})" >&2
    exit 2
fi

echo "atlas shard ${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT} of ${plan_dir}" \
    "on ${SLURMD_NODENAME:-?}, ${SLURM_CPUS_PER_TASK:-1} CPU(s)" >&2
exec "${LUNAR_DUST:-lunar-dust}" atlas run "$plan_dir" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet
