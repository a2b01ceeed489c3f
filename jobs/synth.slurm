#!/bin/bash
# Stage 4: synthetic cases on one prepared heart. Case k is the k-th entry of CARDIOBO_INFARCTS
# (a `--infarct` spec, or a θ file of one field): its noise-free simulation (`cardiobo simulate`:
# the ECG and θ for tools/plot_ecg.py and plot_field.py) and its measured ECG (`cardiobo synth`:
# the same with white noise), into $CARDIOBO_CASES/case<k>/{simulation,measured}.h5, with the entry
# in case<k>/infarct.txt. CPU: a simulation takes seconds at these sizes.
#   jobs/submit.sh synth --dependency=afterok:<prepare job>       # array task k: case k
#   CARDIOBO_PATIENT=patient2 jobs/submit.sh synth
#   bash jobs/synth.slurm                                         # without SLURM: every case
# Variables (and those of jobs/common.sh; estimate needs the same CARDIOBO_SET):
#   CARDIOBO_PATIENT     the patient (default: patient1)
#   CARDIOBO_HEART       its prepared heart (default: $CARDIOBO_OUT/<patient>/heart.h5)
#   CARDIOBO_CASES       the cases' folder (default: $CARDIOBO_OUT/<patient>/cases)
#   CARDIOBO_INFARCTS    the cases, separated by ';' (default: three infarcts,
#                        "segments=7,8 theta=0.5;segments=3,4,9,10 theta=0.5;segments=5,6,11,12 theta=0.5")
#   CARDIOBO_SEED        case k's noise has seed CARDIOBO_SEED + k (default: 1)
#   CARDIOBO_SYNTH_ARGS  more `cardiobo synth` options, e.g. "--snr-db 30"
# Outputs already there are kept, so a requeued job makes only the missing ones; a case folder made
# from another entry is refused (choose another CARDIOBO_CASES).
#SBATCH --job-name=cardiobo-synth
#SBATCH --array=0-2
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=00:30:00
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
source "$jobs/common.sh" synth

heart=${CARDIOBO_HEART:-$out/$patient/heart.h5}
seed=${CARDIOBO_SEED:-1}
[[ $seed =~ ^[0-9]+$ ]] || die "CARDIOBO_SEED=$seed: expected a non-negative integer"
read -ra synth_args <<< "${CARDIOBO_SYNTH_ARGS:-}"
require heart "$heart" geometry CARDIOBO_HEART
is_prepared "$heart" || die "CARDIOBO_HEART=$heart: not prepared (jobs/prepare.slurm prepares it)"
array_indices ${#infarcts[@]} CARDIOBO_INFARCTS
for k in "${indices[@]}"; do
  entry=$(printf "%s" "${infarcts[$k]}" | sed 's/^ *//; s/ *$//')
  dir=$cases/case$k
  mkdir -p "$dir"
  if [ -f "$dir/infarct.txt" ] && [ "$(cat "$dir/infarct.txt")" != "$entry" ]; then
    die "CARDIOBO_INFARCTS: case $k is '$entry' but $dir was made from '$(cat "$dir/infarct.txt")'; choose another CARDIOBO_CASES"
  fi
  echo "$entry" > "$dir/infarct.txt"
  if [ -f "$entry" ]; then theta=(--theta "$entry"); else theta=(--infarct "$entry"); fi
  is_cardiobo simulation "$dir/simulation.h5" ||
    launch 1 "$bin" simulate "$heart" "${theta[@]}" ${forward[@]+"${forward[@]}"} --device "$device" -o "$dir/simulation.h5"
  is_cardiobo ecg "$dir/measured.h5" ||
    launch 1 "$bin" synth "$heart" "${theta[@]}" --seed $((seed + k)) ${synth_args[@]+"${synth_args[@]}"} \
      ${forward[@]+"${forward[@]}"} --device "$device" -o "$dir/measured.h5"
done
