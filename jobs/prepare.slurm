#!/bin/bash
# Stage 2: the forward model's operators of each patient's heart (`cardiobo prepare`: meshfree
# operators, conduction-velocity calibration, BEM ECG transfer; 10–15 s at 1.2–2 k nodes on two
# cores), written into $CARDIOBO_OUT/<patient>/heart.h5 in place, and into heart_fine.h5 where
# jobs/geometry.slurm made one. simulate, synth, estimate and experiment need it; dataset and
# train do not, so this job and jobs/train.slurm can run side by side.
#   jobs/submit.sh prepare --dependency=afterok:<geometry job>       # array task i: patient i
#   bash jobs/prepare.slurm                                          # without SLURM: every patient
# Variables (and those of jobs/common.sh, CARDIOBO_SET among them):
#   CARDIOBO_PATIENTS  patients (default: "patient1 patient2 patient3")
# A heart already prepared is kept: prepare replaces the file by a rename once done, so a
# requeued job prepares only the hearts that are not.
#SBATCH --job-name=cardiobo-prepare
#SBATCH --array=0-2
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=4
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
source "$jobs/common.sh" prepare

array_indices ${#patients[@]} CARDIOBO_PATIENTS
for i in "${indices[@]}"; do
  dir=$out/${patients[$i]}
  require heart "$dir/heart.h5" geometry
  for heart in "$dir/heart.h5" "$dir/heart_fine.h5"; do
    [ -f "$heart" ] || continue
    is_prepared "$heart" ||
      launch 1 "$bin" prepare "$heart" ${forward[@]+"${forward[@]}"} --device "$device"
  done
done
