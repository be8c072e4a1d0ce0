#!/bin/bash
# One shard of a lunar-dust calibration grid, as one task of a Slurm job array: task K of an
# array of N tasks runs the grid points i with i % N == K (`lunar-dust calibrate --shard K/N`),
# each finished point written atomically to OUT_DIR/points/. A rerun task (or a resubmitted
# array) resumes: points already written for the same configuration are skipped.
#
# Usage, with the calibrate arguments every task shares (the grid, the config, the membrane):
#
#   sbatch --array=0-$((N-1)) --cpus-per-task=C scripts/slurm/calibrate.sbatch OUT_DIR \
#       --config config/triaxial_paper.yaml --mu 0.3,0.5,0.7 --mu-r 0,0.1,0.2,0.4
#
# then, once every task has succeeded, the same arguments without --shard fit over the shards'
# points and write the landing configuration (nothing is run again), e.g. as a dependent job:
#
#   sbatch --dependency=afterok:ARRAY_ID --kill-on-invalid-dep=yes --wrap \
#       "lunar-dust calibrate --out-dir OUT_DIR --config ... --mu ... --mu-r ... --out-config FIT.yaml"
#
# Environment: LUNAR_DUST, the program to run (default: `lunar-dust` on PATH). OUT_DIR and the
# specimen cache (the config's cache_dir, or $LUNAR_DUST_CACHE) must be on a filesystem that
# every node sees; the first task to need the compacted specimen makes it (about 15 minutes
# at full size), so make it once beforehand (`lunar-dust triaxial` with the same config) to
# keep the tasks from each making it. See scripts/slurm/README.md.
#
#SBATCH --job-name=calibrate
#SBATCH --output=calibrate-%A_%a.out
set -euo pipefail

if [[ $# -lt 1 ]]; then
    echo "usage: sbatch --array=0-\$((N-1)) $0 OUT_DIR [calibrate arguments...]" >&2
    exit 2
fi
out_dir=$1
shift

if [[ -z ${SLURM_ARRAY_TASK_ID:-} || -z ${SLURM_ARRAY_TASK_COUNT:-} ]]; then
    echo "calibrate.sbatch: not a task of a job array: submit with sbatch --array=0-\$((N-1))" >&2
    exit 2
fi
# --shard K/N covers the grid only if the tasks are exactly 0, 1, ..., N-1.
if [[ ${SLURM_ARRAY_TASK_MIN:-0} -ne 0 ||
    ${SLURM_ARRAY_TASK_MAX:-} -ne $((SLURM_ARRAY_TASK_COUNT - 1)) ]]; then
    echo "calibrate.sbatch: the array must be 0-$((SLURM_ARRAY_TASK_COUNT - 1))" \
        "(got ${SLURM_ARRAY_TASK_COUNT} tasks from ${SLURM_ARRAY_TASK_MIN:-?}" \
        "to ${SLURM_ARRAY_TASK_MAX:-?})" >&2
    exit 2
fi

echo "calibration shard ${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT} into ${out_dir}" \
    "on ${SLURMD_NODENAME:-?}, ${SLURM_CPUS_PER_TASK:-1} CPU(s)" >&2
exec "${LUNAR_DUST:-lunar-dust}" calibrate "$@" --out-dir "$out_dir" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet
