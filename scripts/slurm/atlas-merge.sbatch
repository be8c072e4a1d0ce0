#!/bin/bash
# Merges a lunar-dust atlas whose cases are all run (`lunar-dust atlas merge PLAN_DIR --out
# OUT_FILE`, which refuses an incomplete plan). Submit it after the array of atlas.sbatch:
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID --kill-on-invalid-dep=yes \
#       scripts/slurm/atlas-merge.sbatch PLAN_DIR OUT_FILE
#
# afterok holds it until every task of the array has ended with exit code 0; with
# --kill-on-invalid-dep=yes a failed task cancels it instead of leaving it pending forever.
# scripts/slurm/submit_atlas.sh submits both. Environment: LUNAR_DUST, as for atlas.sbatch.
#
#SBATCH --job-name=atlas-merge
#SBATCH --output=atlas-merge-%j.out
#SBATCH --cpus-per-task=1
set -euo pipefail

if [[ $# -ne 2 ]]; then
    echo "usage: sbatch [--dependency=afterok:ARRAY_JOB_ID] $0 PLAN_DIR OUT_FILE" >&2
    exit 2
fi
exec "${LUNAR_DUST:-lunar-dust}" atlas merge "$1" --out "$2"
