#!/usr/bin/env bash
# Generate the paper-scale dataset (750 scenes x 25 views) with a Slurm job array of 50 tasks.
# Every task runs the same command into the same folder; each makes the scenes i with
# i mod 50 == its index (from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT). The dataset is
# byte-identical to a single-process run. Afterwards: cad2skill finalize /shared/data/paper
#
# The defaults below are the paper's run; the environment overrides them (sbatch passes the
# submitting shell's environment), which is how tests/cluster/slurm_test.sh runs it at test size:
#   CAD2SKILL=build/cad2skill CONFIG=... SCENES=4 VIEWS=2 OUT=... EXTRA="--spp 2" sbatch ...
#
#SBATCH --job-name=cad2skill-generate
#SBATCH --array=0-49
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=logs/generate_%a.log
set -euo pipefail
# EXTRA: further generate flags, split on spaces (no flag value here contains one).
# shellcheck disable=SC2086
"${CAD2SKILL:-cad2skill}" generate --config "${CONFIG:-configs/paper.yaml}" \
  --scenes "${SCENES:-750}" --views "${VIEWS:-25}" ${EXTRA:-} --out "${OUT:-/shared/data/paper}"

# Then, once: sbatch --dependency=afterok:$SLURM_ARRAY_JOB_ID --wrap "cad2skill finalize /shared/data/paper"
