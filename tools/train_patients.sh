#!/usr/bin/env bash
# Trains the VAE of each of the three patients (configs/hearts/patient{1,2,3}.yaml) on this
# machine: geometry → dataset, then every training, then encode and the latent-space figures.
# Everything lands in out/<patient>/: vae.h5 (d = 2, the paper's) and vae_d<d>.h5 for each further
# --latent-dims entry; with --mixture-dims, vae_mix_d<d>.h5 trained on train_mix.h5 (a quarter
# coronary territories, a quarter segment unions, the rest the paper's grown regions: docs/dataset.md).
# Other arguments go to `cardiobo train` (e.g. --epochs 20).
#   tools/train_patients.sh                       # --device auto
#   tools/train_patients.sh --device cuda         # or cpu; passed to train and encode
#   tools/train_patients.sh --device cpu --jobs 2 --latent-dims "2 5"
#   tools/train_patients.sh --device cuda --latent-dims "2 5" --mixture-dims 5
#   SAMPLES=20000 tools/train_patients.sh --epochs 10    # a quicker run
#   CARDIOBO=build-cuda/bin/cardiobo PYTHON=python3 tools/train_patients.sh --device cuda
# --jobs J runs J trainings at a time, each on OMP_NUM_THREADS / J threads (OMP_NUM_THREADS
# defaults to the cores): on the CPU two one-thread trainings do ~1.6× the samples per second of
# one two-thread training (docs/vae.md). A VAE's bits depend on its thread count, so keep --jobs
# when resuming. A run that is interrupted continues from its checkpoints when started again
# (--resume); delete out/<patient>/ to start over.
set -euo pipefail
cd "$(dirname "$0")/.."
device=auto jobs=1 latent_dims=2 mixture_dims=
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
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "train_patients: --jobs $jobs: a positive whole number" >&2; exit 2; }
for d in $latent_dims $mixture_dims; do
  [[ $d =~ ^[1-9][0-9]*$ ]] || { echo "train_patients: --latent-dims '$latent_dims' --mixture-dims '$mixture_dims': $d is not a positive whole number" >&2; exit 2; }
done
cardiobo=${CARDIOBO:-build/bin/cardiobo}
python=${PYTHON:-/usr/bin/python3}
samples=${SAMPLES:-120000}
patients="patient1 patient2 patient3"
for patient in $patients; do
  out=out/${patient}
  mkdir -p "${out}"
  # Kept from an earlier run: both are deterministic, and a resumed train checks that they match.
  [ -f "${out}/heart.h5" ] || $cardiobo geometry --config configs/hearts/${patient}.yaml -o "${out}/heart.h5"
  [ -f "${out}/train.h5" ] || $cardiobo dataset "${out}/heart.h5" -o "${out}/train.h5" --samples "${samples}"
  if [ -n "$mixture_dims" ] && [ ! -f "${out}/train_mix.h5" ]; then
    $cardiobo dataset "${out}/heart.h5" -o "${out}/train_mix.h5" --samples "${samples}" \
      --territory-fraction 0.25 --segment-fraction 0.25
  fi
done

# One training: [train arguments…] patient d set; set "paper" gives vae.h5 for d = 2 and vae_d<d>.h5
# otherwise, "mix" vae_mix_d<d>.h5 on train_mix.h5. Its output goes to a log beside the VAE
# (appended, so a resumed training keeps its history), so that trainings running together do not
# interleave.
train_one() {
  local patient=${*: -3:1} d=${*: -2:1} set=${*: -1}
  set -- "${@:1:$#-3}"
  local out=out/$patient name=vae.h5 data=train.h5
  [ "$d" = 2 ] || name=vae_d$d.h5
  [ "$set" = paper ] || { name=vae_mix_d$d.h5; data=train_mix.h5; }
  OMP_NUM_THREADS=$threads $cardiobo train "${out}/heart.h5" "${out}/${data}" -o "${out}/${name}" \
    --latent-dim "$d" --device "${device}" --resume "$@" >> "${out}/${name%.h5}.log" 2>&1 ||
    { echo "train_patients: training ${out}/${name} failed:" >&2; tail -3 "${out}/${name%.h5}.log" >&2; return 1; }
  echo "train_patients: ${out}/${name}: $(grep -o 'trained .*samples/s)' "${out}/${name%.h5}.log" | tail -1)"
}
threads=${OMP_NUM_THREADS:-$(nproc)}
threads=$(( threads / jobs > 0 ? threads / jobs : 1 ))
export cardiobo device threads
export -f train_one
{ for d in $latent_dims; do for patient in $patients; do echo "$patient $d paper"; done; done
  for d in $mixture_dims; do for patient in $patients; do echo "$patient $d mix"; done; done; } |
  xargs -P "$jobs" -L 1 bash -c 'train_one "$@"' train_one ${train_args[@]+"${train_args[@]}"}

for patient in $patients; do
  out=out/${patient}
  $cardiobo encode "${out}/vae.h5" "${out}/train.h5" -o "${out}/codes.h5" --device "${device}"
  if "$python" -c "import h5py, matplotlib" 2>/dev/null; then
    "$python" tools/plot_latent.py "${out}/codes.h5" --vae "${out}/vae.h5" --heart "${out}/heart.h5" \
      --maps "${out}/latent_maps.png" -o "${out}/latent.png"
  else
    echo "train_patients: ${python} has no h5py or matplotlib; the latent figures of ${patient} are skipped"
  fi
done
echo "train_patients: VAEs in out/patient{1,2,3}/vae*.h5 (logs beside them), figures out/*/latent*.png"
