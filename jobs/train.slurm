#!/bin/bash
# Trains one VAE per patient heart on a GPU node: array task i takes patient i+1 from
# configs/hearts/. Per heart: geometry (a few seconds; `prepare` is not needed for dataset or
# train), the 120 000-mask training set, then `cardiobo train` with the paper's network.
#   sbatch jobs/train.slurm                  # from the repository root, after tools/setup.sh
#   sbatch --array=1 jobs/train.slurm        # patient2 only
# A job that is killed or requeued continues from out/<patient>/vae.h5.checkpoint.h5 (--resume
# starts afresh when there is none), and an existing geometry or dataset is reused.
#SBATCH --job-name=cardiobo-train
#SBATCH --array=0-2
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=8
#SBATCH --gres=gpu:1
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=cardiobo-train-%A_%a.log
set -euo pipefail
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-8}
patients=(patient1 patient2 patient3)
patient=${patients[${SLURM_ARRAY_TASK_ID:-0}]}
out=out/${patient}
mkdir -p "${out}"
cardiobo=build/bin/cardiobo
[ -f "${out}/heart.h5" ] || $cardiobo geometry --config configs/hearts/${patient}.yaml -o "${out}/heart.h5"
[ -f "${out}/train.h5" ] || $cardiobo dataset "${out}/heart.h5" -o "${out}/train.h5" --samples 120000
$cardiobo train "${out}/heart.h5" "${out}/train.h5" -o "${out}/vae.h5" --device "${CARDIOBO_DEVICE:-auto}" --resume
$cardiobo encode "${out}/vae.h5" "${out}/train.h5" -o "${out}/codes.h5" --device "${CARDIOBO_DEVICE:-auto}"
