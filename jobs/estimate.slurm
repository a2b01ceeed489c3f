#!/bin/bash
# Stage 5: BO-VAE estimates of θ (`cardiobo estimate`), one per measured ECG, each on
# CARDIOBO_RANKS MPI ranks (a GPU each where jobs/submit.sh asks for them): every rank runs the same optimiser and simulates its
# share of each batch of --batch points, so the batch is the number of ranks unless CARDIOBO_BATCH
# says otherwise (a batch smaller than the ranks leaves ranks idle). The estimate of
# <folder>/measured.h5 is <folder>/<CARDIOBO_ESTIMATE_NAME>.h5 (+ .xdmf).
#   jobs/submit.sh estimate --dependency=afterok:<synth job>:<train job>   # array task k: case k
#   jobs/submit.sh estimate --ntasks=8                     # 8 ranks, batches of 8
#   CARDIOBO_GPUS=0 jobs/submit.sh estimate                # on a CPU-only partition
#   CARDIOBO_ECGS=/data/p7/ecg.h5 jobs/submit.sh estimate  # a measurement of your own
#   sbatch jobs/estimate.slurm                             # the header's cases 0-2, no GPU
#   CARDIOBO_RANKS=2 bash jobs/estimate.slurm              # without SLURM: every case under mpirun -n 2
# Variables (and those of jobs/common.sh; CARDIOBO_SET as synth was given it):
#   CARDIOBO_PATIENT         the patient (default: patient1)
#   CARDIOBO_HEART           its prepared heart (default: $CARDIOBO_OUT/<patient>/heart.h5)
#   CARDIOBO_VAE             the heart's VAE (default: $CARDIOBO_OUT/<patient>/vae.h5)
#   CARDIOBO_CASES           jobs/synth.slurm's folder (default: $CARDIOBO_OUT/<patient>/cases)
#   CARDIOBO_ECGS            measurements, separated by spaces (default: case0, case1, ... of
#                            CARDIOBO_CASES, each folder's measured.h5)
#   CARDIOBO_ESTIMATE_NAME   the estimate's file name without .h5 (default: estimate)
#   CARDIOBO_BATCH           --batch (default: CARDIOBO_RANKS)
#   CARDIOBO_ESTIMATE_ARGS   more `cardiobo estimate` options, e.g. "--budget 105 --acquisition ei"
# The estimate checkpoints after every iteration into <estimate>.h5.checkpoint.h5; a requeued job
# (or the same job submitted again) resumes from it and gives the uninterrupted run's result. A
# resumed run must have the options of the first (the same ranks, unless CARDIOBO_BATCH fixes the
# batch); a larger --budget extends a finished one.
#SBATCH --job-name=cardiobo-estimate
#SBATCH --array=0-2
#SBATCH --ntasks=4
#SBATCH --cpus-per-task=4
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
source "$jobs/common.sh" estimate

heart=${CARDIOBO_HEART:-$out/$patient/heart.h5}
vae=${CARDIOBO_VAE:-$out/$patient/vae.h5}
name=${CARDIOBO_ESTIMATE_NAME:-estimate}
batch=${CARDIOBO_BATCH:-$ranks}
[[ $batch =~ ^[1-9][0-9]*$ ]] || die "CARDIOBO_BATCH=$batch: expected a positive integer"
if [ "$batch" -lt "$ranks" ]; then
  echo "jobs/estimate.slurm: CARDIOBO_BATCH=$batch < $ranks ranks: $((ranks - batch)) rank(s) will idle" >&2
fi
read -ra estimate_args <<< "${CARDIOBO_ESTIMATE_ARGS:-}"
read -ra ecgs <<< "${CARDIOBO_ECGS:-}"
if [ ${#ecgs[@]} -eq 0 ]; then
  # Case k is array task k, so the list follows the case numbers, not the glob's order.
  for ((k = 0; ; k++)); do
    [ -d "$cases/case$k" ] || break
    ecgs+=("$cases/case$k/measured.h5")
  done
  [ ${#ecgs[@]} -gt 0 ] || die "CARDIOBO_CASES=$cases: no case0/ (jobs/synth.slurm makes the cases; or set CARDIOBO_ECGS)"
fi
# Each estimate lies beside its measurement, so two measurements of one folder would share one.
declare -A folder_of
for ecg in "${ecgs[@]}"; do
  folder=$(dirname "$ecg")
  [ -z "${folder_of[$folder]:-}" ] ||
    die "CARDIOBO_ECGS: $ecg and ${folder_of[$folder]} are in one folder and would share $folder/$name.h5"
  folder_of[$folder]=$ecg
done
require heart "$heart" geometry CARDIOBO_HEART
is_prepared "$heart" || die "CARDIOBO_HEART=$heart: not prepared (jobs/prepare.slurm prepares it)"
require vae "$vae" train CARDIOBO_VAE
array_indices ${#ecgs[@]} CARDIOBO_ECGS
for k in "${indices[@]}"; do
  ecg=${ecgs[$k]}
  require ecg "$ecg" synth CARDIOBO_ECGS
  output=$(dirname "$ecg")/$name.h5
  resume=()
  if [ -f "$output.checkpoint.h5" ]; then resume=(--resume); fi
  launch "$ranks" "$bin" estimate "$heart" "$vae" --ecg "$ecg" -o "$output" --batch "$batch" ${resume[@]+"${resume[@]}"} \
    ${forward[@]+"${forward[@]}"} --device "$device" ${estimate_args[@]+"${estimate_args[@]}"}
done
