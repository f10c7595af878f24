#!/bin/bash
# One array task per line of jobs-reward-convergence.txt; each job trains single-threaded and
# skips itself if its eval.json exists, so resubmitting resumes an interrupted sweep.
# Submit from the repository root after `cargo build --release -p trainer`:
#   sbatch results/experiments-v2/jobs-reward-convergence.slurm
# then merge: target/release/trainer experiment reward-convergence --out 'results/experiments-v2' --seeds 10 --collect
#SBATCH --job-name=ma-head-net-reward-convergence
#SBATCH --array=1-360
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=06:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
export TRAINER="${TRAINER:-target/release/trainer}"
sed -n "${SLURM_ARRAY_TASK_ID}p" 'results/experiments-v2/jobs-reward-convergence.txt' | bash
