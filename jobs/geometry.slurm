#!/bin/bash
# Stage 1: each patient's heart–torso geometry (CPU, a few seconds each), from
# configs/hearts/<patient>.yaml into $CARDIOBO_OUT/<patient>/heart.h5 (+ .xdmf); with CARDIOBO_FINE=1
# also heart_fine.h5, the same patient at twice the nodes (the measuring heart of mismatch27).
#   jobs/submit.sh geometry                    # one array task per patient: task i builds patient i
#   sbatch jobs/geometry.slurm                 # the same for the header's three patients (--array=0-2)
#   bash jobs/geometry.slurm                   # without SLURM: every patient in turn
# Variables (and those of jobs/common.sh):
#   CARDIOBO_PATIENTS       patients by config name (default: "patient1 patient2 patient3")
#   CARDIOBO_GEOMETRY_ARGS  more `cardiobo geometry` options, e.g. "--nodes 400"
#   CARDIOBO_FINE           1: also heart_fine.h5 (default: 0)
# A heart already built is kept (delete it to build it again), so a requeued job builds only what
# is missing.
#SBATCH --job-name=cardiobo-geometry
#SBATCH --array=0-2
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=00:10:00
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
source "$jobs/common.sh" geometry

read -ra geometry_args <<< "${CARDIOBO_GEOMETRY_ARGS:-}"
fine=${CARDIOBO_FINE:-0}
case $fine in 0 | 1) ;; *) die "CARDIOBO_FINE=$fine: expected 0 or 1" ;; esac
array_indices ${#patients[@]} CARDIOBO_PATIENTS
for i in "${indices[@]}"; do
  patient=${patients[$i]}
  config=$root/configs/hearts/$patient.yaml
  [ -f "$config" ] || die "CARDIOBO_PATIENTS: $config: no such patient config"
  dir=$out/$patient
  mkdir -p "$dir"
  is_cardiobo heart "$dir/heart.h5" ||
    launch 1 "$bin" geometry --config "$config" ${geometry_args[@]+"${geometry_args[@]}"} --device "$device" -o "$dir/heart.h5"
  if [ "$fine" = 1 ] && ! is_cardiobo heart "$dir/heart_fine.h5"; then
    # The same patient at twice the nodes: the config the heart was made with, every override
    # applied, only its node count doubled.
    "$bin" info "$dir/heart.h5" --config | sed '1,/^config used:$/d' > "$dir/heart_fine.yaml"
    nodes=$(awk '/^heart:/ {h = 1; next} /^[^ ]/ {h = 0} h && /^  nodes:/ {print $2; exit}' "$dir/heart_fine.yaml")
    [[ $nodes =~ ^[1-9][0-9]*$ ]] ||
      die "CARDIOBO_FINE=1: $dir/heart.h5: its config sets no heart.nodes to double (a spacing or an imported mesh)"
    launch 1 "$bin" geometry --config "$dir/heart_fine.yaml" --nodes $((2 * nodes)) --device "$device" -o "$dir/heart_fine.h5"
  fi
done
