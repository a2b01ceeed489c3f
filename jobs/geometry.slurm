#!/bin/bash
# Builds the three patients' heart–torso geometry (CPU only, a few seconds each).
#   sbatch jobs/geometry.slurm            # from the repository root, after tools/setup.sh
#SBATCH --job-name=cardiobo-geometry
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=4
#SBATCH --time=00:10:00
#SBATCH --output=cardiobo-geometry-%j.log
set -euo pipefail
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-4}
mkdir -p out
for patient in patient1 patient2 patient3; do
  build/bin/cardiobo geometry --config configs/hearts/${patient}.yaml -o out/${patient}.h5
done
