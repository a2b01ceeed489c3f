#!/usr/bin/env bash
# The inputs of configs/experiments/synthetic27.yaml and mismatch27.yaml, per patient in
# out/<patient>/: the heart and its d = 2 VAE (tools/train_patients.sh, the paper's scale), the
# heart prepared (operators and ECG transfer), a d = 5 VAE on the same training set, and a finer
# discretisation of the same patient at twice the nodes, prepared, for the study without the
# inverse crime. Steps already done are kept, so an interrupted run continues where it stopped.
#   tools/study_inputs.sh --device cuda       # then: cardiobo experiment configs/experiments/synthetic27.yaml -o out/synthetic27
#   SAMPLES=20000 tools/study_inputs.sh --epochs 10   # a quicker set (extra arguments go to train)
#   OMP_NUM_THREADS=2 tools/study_inputs.sh --device cpu --jobs 2   # two trainings at a time
#   tools/study_inputs.sh --latent-dims 2     # no d = 5 VAEs: enough for ablation27
#   tools/study_inputs.sh --mixture-dims 5    # and the d = 5 VAE of a mixed set: synthetic27, territory27*, blobs27*
set -euo pipefail
cd "$(dirname "$0")/.."
device=auto
jobs=1
latent_dims="2 5"
mixture_dims=
train_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --device) device="$2"; shift 2 ;;
    --device=*) device="${1#--device=}"; shift ;;
    --jobs) jobs="$2"; shift 2 ;;
    --jobs=*) jobs="${1#--jobs=}"; shift ;;
    --latent-dims) latent_dims="$2"; shift 2 ;;
    --latent-dims=*) latent_dims="${1#--latent-dims=}"; shift ;;
    --mixture-dims) mixture_dims="$2"; shift 2 ;;
    --mixture-dims=*) mixture_dims="${1#--mixture-dims=}"; shift ;;
    *) train_args+=("$1"); shift ;;
  esac
done
cardiobo=${CARDIOBO:-build/bin/cardiobo}
tools/train_patients.sh --device "${device}" --jobs "${jobs}" --latent-dims "${latent_dims}" --mixture-dims "${mixture_dims}" \
  ${train_args[@]+"${train_args[@]}"}
for patient in patient1 patient2 patient3; do
  out=out/${patient}
  # prepare adds the operators to the heart file in place; the VAE's heart identity is unchanged.
  [ -f "${out}/prepared.done" ] || { $cardiobo prepare "${out}/heart.h5" --device "${device}" && touch "${out}/prepared.done"; }
  nodes=$(grep -E '^\s+nodes:' "configs/hearts/${patient}.yaml" | head -1 | awk '{print $2}')
  if [ ! -f "${out}/fine.done" ]; then
    $cardiobo geometry --config "configs/hearts/${patient}.yaml" --nodes $((2 * nodes)) -o "${out}/heart_fine.h5"
    $cardiobo prepare "${out}/heart_fine.h5" --device "${device}"
    touch "${out}/fine.done"
  fi
done
echo "study_inputs: out/patient{1,2,3}/{heart,heart_fine}.h5 prepared, VAEs of d = ${latent_dims// /, }${mixture_dims:+; of the mixed set, d = ${mixture_dims// /, }}"
