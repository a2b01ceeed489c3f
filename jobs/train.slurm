#!/bin/bash
# Stage 3: one VAE per patient heart, on a GPU where the job has one: the training set of infarct masks
# (`cardiobo dataset`, CPU), `cardiobo train` with the paper's network, then the training set's
# codes (`cardiobo encode`, for tools/plot_latent.py), into $CARDIOBO_OUT/<patient>/{train,
# <CARDIOBO_VAE_NAME>, <CARDIOBO_VAE_NAME>_codes}.h5. Needs the heart (jobs/geometry.slurm), not
# its operators.
#   jobs/submit.sh train --dependency=afterok:<geometry job>        # array task i: patient i, a GPU each
#   CARDIOBO_GPUS=0 jobs/submit.sh train                            # on a CPU-only partition
#   jobs/submit.sh train --array=1                                  # patient2 only
#   CARDIOBO_VAE_NAME=vae_d5 CARDIOBO_TRAIN_ARGS="--latent-dim 5" jobs/submit.sh train   # synthetic27's d = 5 VAEs
#   sbatch jobs/train.slurm                                         # no GPU asked for: --device auto finds none
#   bash jobs/train.slurm                                           # without SLURM: every patient
# Variables (and those of jobs/common.sh):
#   CARDIOBO_PATIENTS      patients (default: "patient1 patient2 patient3")
#   CARDIOBO_SAMPLES       masks in the training set (default: 120000, the paper's)
#   CARDIOBO_DATASET_ARGS  more `cardiobo dataset` options, e.g. "--seed 2"
#   CARDIOBO_VAE_NAME      the VAE file's name without .h5 (default: vae)
#   CARDIOBO_TRAIN_ARGS    more `cardiobo train` options, e.g. "--epochs 30 --hidden 256"
# A requeued job keeps the training set (deterministic) and continues training from
# <name>.h5.checkpoint.h5, written after every epoch (`train --resume`: bit for bit the weights of
# an uninterrupted run; afresh when there is none; with a larger --epochs it trains a finished
# VAE further).
#SBATCH --job-name=cardiobo-train
#SBATCH --array=0-2
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=%x-%A_%a.log
set -euo pipefail
# sbatch runs a copy of this file from its spool folder: common.sh is looked for in CARDIOBO_ROOT,
# beside this file, then in the folder sbatch was called from.
for jobs in ${CARDIOBO_ROOT:+"$CARDIOBO_ROOT/jobs"} "$(dirname "$0")" "${SLURM_SUBMIT_DIR:-.}/jobs"; do
  [ -f "$jobs/common.sh" ] && break
done
[ -f "$jobs/common.sh" ] || { echo "$0: jobs/common.sh: not found; set CARDIOBO_ROOT to the repository" >&2; exit 1; }
source "$jobs/common.sh" train

read -ra dataset_args <<< "${CARDIOBO_DATASET_ARGS:-}"
read -ra train_args <<< "${CARDIOBO_TRAIN_ARGS:-}"
samples=${CARDIOBO_SAMPLES:-120000}
name=${CARDIOBO_VAE_NAME:-vae}
array_indices ${#patients[@]} CARDIOBO_PATIENTS
for i in "${indices[@]}"; do
  dir=$out/${patients[$i]}
  require heart "$dir/heart.h5" geometry
  is_cardiobo dataset "$dir/train.h5" ||
    launch 1 "$bin" dataset "$dir/heart.h5" -o "$dir/train.h5" --samples "$samples" ${dataset_args[@]+"${dataset_args[@]}"}
  launch 1 "$bin" train "$dir/heart.h5" "$dir/train.h5" -o "$dir/$name.h5" --device "$device" --resume \
    ${train_args[@]+"${train_args[@]}"}
  launch 1 "$bin" encode "$dir/$name.h5" "$dir/train.h5" -o "$dir/${name}_codes.h5" --device "$device"
done
