#!/usr/bin/env bash
# Generate the paper-scale dataset (750 scenes x 25 views) with a Slurm job array of 50 tasks.
# Every task runs the same command into the same folder; each makes the scenes i with
# i mod 50 == its index (from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT). The dataset is
# byte-identical to a single-process run. Afterwards: cad2skill finalize /shared/data/paper
#
#SBATCH --job-name=cad2skill-generate
#SBATCH --array=0-49
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=logs/generate_%a.log
set -euo pipefail
cad2skill generate --config configs/paper.yaml --scenes 750 --views 25 --out /shared/data/paper

# Then, once: sbatch --dependency=afterok:$SLURM_ARRAY_JOB_ID --wrap "cad2skill finalize /shared/data/paper"
