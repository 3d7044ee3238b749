#!/bin/bash
# aigd ingest as a Slurm job array, one shard per task (docs/distributed.md):
#   SESSIONS=/shared/corpus/sessions WORK=/shared/corpus/work sbatch deploy/slurm/ingest.sbatch
# SESSIONS holds the session directories and WORK is the work dir, both on a file system that
# every node mounts at the same path; AIGD names the binary when aigd is not on the PATH.
# sbatch passes the submitting shell's environment on (--export=ALL).
#SBATCH --job-name=aigd-ingest
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --output=aigd-ingest-%A_%a.log
set -euo pipefail
exec "${AIGD:-aigd}" ingest "${SESSIONS:?set SESSIONS to the folder of session directories}"/*/ \
  -o "${WORK:?set WORK to the work dir}" --shard-from-env --jobs "${SLURM_CPUS_PER_TASK:-1}"
