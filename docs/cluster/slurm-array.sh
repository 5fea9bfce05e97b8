#!/usr/bin/env bash
# Grade a large batch as a Slurm job array: N shards, then one merge job.
#
#   LAB=labs/01_thermostat SUBMISSIONS=downloads/lab1 OUT=grades/lab1 SHARDS=8 \
#       bash docs/cluster/slurm-array.sh
#
# Run on a login node, this submits itself as an array of SHARDS tasks (each grades
# `--shard I/SHARDS` into $OUT/shards/I) and a merge job that starts when every task
# succeeded (`afterok`) and writes the gradebook into $OUT. Inside the array
# (SLURM_ARRAY_TASK_ID set) it grades one shard; with GRADER_MERGE=1 it merges.
# OUT must be on a file system every node sees. GRADER names the grader command
# (default: grader, from the virtual environment the job activates).
#SBATCH --job-name=grade
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=01:00:00
set -euo pipefail
: "${LAB:?set LAB to the lab folder or name}"
: "${SUBMISSIONS:?set SUBMISSIONS to the folder or zip of submissions}"
: "${OUT:?set OUT to the output folder}"
SHARDS="${SHARDS:-8}"
JOBS="${JOBS:-${SLURM_CPUS_PER_TASK:-2}}"
GRADER="${GRADER:-grader}"

if [ "${GRADER_MERGE:-0}" = 1 ]; then
    shards=()
    for i in $(seq 1 "$SHARDS"); do shards+=("$OUT/shards/$i"); done
    exec $GRADER merge "${shards[@]}" --out "$OUT"
elif [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
    exec $GRADER -q grade "$LAB" "$SUBMISSIONS" --out "$OUT/shards/$SLURM_ARRAY_TASK_ID" \
        --jobs "$JOBS" --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" ${GRADER_ARGS:-}
else
    array=$(sbatch --parsable --array="1-$SHARDS" --export=ALL "$0")
    sbatch --dependency="afterok:$array" --export=ALL,GRADER_MERGE=1 --job-name=grade-merge "$0"
    echo "submitted array $array ($SHARDS shards) and its merge"
fi
