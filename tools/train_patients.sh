#!/usr/bin/env bash
# Trains the VAE of each of the three patients (configs/hearts/patient{1,2,3}.yaml), one after
# the other, on this machine: geometry → dataset → train → encode, and the latent-space figures.
# Everything lands in out/<patient>/. Extra arguments go to `cardiobo train` (e.g. --epochs 20).
#   tools/train_patients.sh                       # --device auto
#   tools/train_patients.sh --device cuda         # or cpu; passed to train and encode
#   SAMPLES=20000 tools/train_patients.sh --epochs 10    # a quicker run
#   CARDIOBO=build-cuda/bin/cardiobo PYTHON=python3 tools/train_patients.sh --device cuda
# A run that is interrupted continues from its checkpoint when started again (--resume); delete
# out/<patient>/ to start over.
set -euo pipefail
cd "$(dirname "$0")/.."
device=auto
train_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --device) device="$2"; shift 2 ;;
    --device=*) device="${1#--device=}"; shift ;;
    *) train_args+=("$1"); shift ;;
  esac
done
cardiobo=${CARDIOBO:-build/bin/cardiobo}
python=${PYTHON:-/usr/bin/python3}
samples=${SAMPLES:-120000}
for patient in patient1 patient2 patient3; do
  out=out/${patient}
  mkdir -p "${out}"
  # Kept from an earlier run: both are deterministic, and a resumed train checks that they match.
  [ -f "${out}/heart.h5" ] || $cardiobo geometry --config configs/hearts/${patient}.yaml -o "${out}/heart.h5"
  [ -f "${out}/train.h5" ] || $cardiobo dataset "${out}/heart.h5" -o "${out}/train.h5" --samples "${samples}"
  $cardiobo train "${out}/heart.h5" "${out}/train.h5" -o "${out}/vae.h5" --device "${device}" --resume \
    ${train_args[@]+"${train_args[@]}"}
  $cardiobo encode "${out}/vae.h5" "${out}/train.h5" -o "${out}/codes.h5" --device "${device}"
  if "$python" -c "import h5py, matplotlib" 2>/dev/null; then
    "$python" tools/plot_latent.py "${out}/codes.h5" --vae "${out}/vae.h5" --heart "${out}/heart.h5" \
      --maps "${out}/latent_maps.png" -o "${out}/latent.png"
  else
    echo "train_patients: ${python} has no h5py or matplotlib; the latent figures of ${patient} are skipped"
  fi
done
echo "train_patients: VAEs in out/patient{1,2,3}/vae.h5, figures out/*/latent*.png"
