#!/bin/bash
# One shard of a trimer stability diagram per SLURM array task.
#
#   sbatch --array=1-8 examples/diagram.sbatch                  # 8 shards
#   sbatch --dependency=afterok:JOBID --wrap \
#       "trimer merge $PWD/diagram-theta5/shard-* --out $PWD/diagram-theta5/all"
#
# Shard K of N computes the diagram's tasks i with i % N == K - 1 (one sweep
# per family) into OUT/shard-K; `trimer merge` joins the shards into the files
# an unsharded run writes (lines.csv, landmarks.json, diagram.svg, ...).
# Every finished point is durable: resubmitting the same array after a
# timeout or preemption resumes each shard where it stopped.
#
# Settings (environment, with defaults):
#   TRIMER        the trimer binary                  [trimer on PATH]
#   OUT           output directory, on a shared file system [$PWD/diagram-theta5]
#   DIAGRAM_ARGS  what to compute                    [--plane volume --theta 5 --resolution paper]
#   SHARDS        N, when the array is not 1-N       [$SLURM_ARRAY_TASK_COUNT]
#SBATCH --job-name=trimer-diagram
#SBATCH --cpus-per-task=2
#SBATCH --time=04:00:00
#SBATCH --output=trimer-diagram-%A_%a.log
set -euo pipefail
: "${TRIMER:=trimer}"
: "${OUT:=$PWD/diagram-theta5}"
: "${DIAGRAM_ARGS:=--plane volume --theta 5 --resolution paper}"
K=${SLURM_ARRAY_TASK_ID:?submit as an array job: sbatch --array=1-N $0}
N=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT unset: set SHARDS=N}}
mkdir -p "$OUT"
# shellcheck disable=SC2086  # DIAGRAM_ARGS is a list of options
exec "$TRIMER" diagram $DIAGRAM_ARGS --jobs "${SLURM_CPUS_PER_TASK:-1}" --shard "$K/$N" --out "$OUT/shard-$K"
