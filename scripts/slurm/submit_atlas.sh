#!/usr/bin/env bash
# Submits a lunar-dust atlas to Slurm: an array of N tasks of atlas.sbatch (task K runs shard
# K/N of the plan), then atlas-merge.sbatch, held until every task has succeeded
# (--dependency=afterok, and --kill-on-invalid-dep=yes cancels it if one fails).
#
# Usage: scripts/slurm/submit_atlas.sh PLAN_DIR N OUT_FILE [extra sbatch args...]
#
#   PLAN_DIR   a folder made by `lunar-dust atlas plan ... --out PLAN_DIR`
#   N          how many array tasks (shards)
#   OUT_FILE   the merged atlas
#   extra      passed to both submissions, e.g. --partition=P --account=A --time=2:00:00
#              --cpus-per-task=C (each task then runs C cases at once)
#
# Prints the two job ids, "ARRAY_ID MERGE_ID", on one line of standard output. The tasks' and
# the merge's output go to PLAN_DIR/slurm-logs/. LUNAR_DUST names the program the jobs run
# (default: lunar-dust on PATH); sbatch's default --export=ALL hands it to them.
set -euo pipefail

usage() {
    echo "usage: $0 PLAN_DIR N OUT_FILE [extra sbatch args...]" >&2
    exit 2
}
[[ $# -ge 3 ]] || usage
plan_dir=$1
n=$2
out=$3
shift 3
[[ $n =~ ^[1-9][0-9]*$ ]] || { echo "$0: N must be a positive integer, not '$n'" >&2; usage; }
[[ -f $plan_dir/plan.json ]] || {
    echo "$0: $plan_dir/plan.json not found: make the plan first (lunar-dust atlas plan)" >&2
    exit 2
}
[[ -d $(dirname "$out") ]] || {
    echo "$0: the folder of $out does not exist" >&2
    exit 2
}

# Absolute paths, so the jobs find them whatever their working directory.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
plan_dir=$(cd "$plan_dir" && pwd)
out=$(cd "$(dirname "$out")" && pwd)/$(basename "$out")
logs=$plan_dir/slurm-logs
mkdir -p "$logs"

# --parsable prints "ID" or "ID;CLUSTER".
array=$(sbatch --parsable --array="0-$((n - 1))" --output="$logs/atlas-%A_%a.out" "$@" \
    "$here/atlas.sbatch" "$plan_dir")
array=${array%%;*}
if ! merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes \
    --output="$logs/atlas-merge-%j.out" "$@" "$here/atlas-merge.sbatch" "$plan_dir" "$out"); then
    echo "$0: array job $array is submitted, but the merge was refused: submit it by hand" \
        "(sbatch --dependency=afterok:$array --kill-on-invalid-dep=yes" \
        "$here/atlas-merge.sbatch $plan_dir $out) or cancel the array (scancel $array)" >&2
    exit 1
fi
merge=${merge%%;*}
echo "array job $array ($n tasks), merge job $merge -> $out; logs in $logs" >&2
echo "$array $merge"
