#!/usr/bin/env bash
# Set-up (tools/setup.sh), then the whole pipeline on the embedded default, patient1 (1 503 nodes),
# with a demo-size VAE: geometry, the forward model's operators, a simulation of a healthy heart
# and an anteroseptal infarct with the 12-lead ECG and the activation map as PNG; then the VAE's
# training set and training, a synthetic 120-lead measurement of an inferior infarct at 20 dB and
# its BO-VAE estimate (ei-post1, 105 evaluations) with the convergence and latent-search figures
# and its one-page report (measured vs fitted ECG, maps, trace, settings).
# Ends with the estimate's Dice, RMSE and evaluations. Everything lands in out/demo/ (HDF5 + XDMF for
# ParaView). About 4 minutes on two CPU cores after the build (docs/results.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
mkdir -p out/demo
cardiobo=build/bin/cardiobo
python=/usr/bin/python3
# A single-field simulation of this size runs on one thread anyway (docs/performance.md) and two
# training threads are slower than one when the other core is busy (docs/vae.md), so every command
# gets one thread and the second core trains the VAE while the first prepares and simulates
# (prepare replaces the heart file by a rename, so training never reads half a file).
export OMP_NUM_THREADS=1
start=$SECONDS

$cardiobo geometry -o out/demo/patient1.h5
# The VAE of docs/results.md (30 000 masks, 30 epochs, hidden 256) instead of the paper's 120 000,
# 85 and 512, which would take ~25 min here (docs/vae.md); it trains in ~2 min beside prepare.
$cardiobo dataset out/demo/patient1.h5 -o out/demo/train.h5 --samples 30000 --seed 2
$cardiobo train -q out/demo/patient1.h5 out/demo/train.h5 -o out/demo/vae.h5 --epochs 30 --hidden 256 --seed 3 &
training=$!
$cardiobo prepare out/demo/patient1.h5
$cardiobo simulate out/demo/patient1.h5 --infarct "segments=7,8 theta=0.5" --infarct "segments=1 theta=0.15" -o out/demo/simulation.h5
$cardiobo info out/demo/simulation.h5
$python tools/plot_ecg.py out/demo/simulation.h5 --field 0 --compare out/demo/simulation.h5 --compare-field 1 -o out/demo/ecg12.png
$python tools/plot_field.py out/demo/simulation.h5 --quantity activation --field 0 -o out/demo/activation.png
$cardiobo synth out/demo/patient1.h5 --infarct "segments=3,4,9,10 theta=0.5" --seed 4 -o out/demo/measured.h5
wait "$training"
$cardiobo estimate out/demo/patient1.h5 out/demo/vae.h5 --ecg out/demo/measured.h5 -o out/demo/estimate.h5
$python tools/plot_bo.py out/demo/estimate.h5 -o out/demo/convergence.png --vae out/demo/vae.h5 --search out/demo/search.png
$python tools/report.py out/demo/estimate.h5 -o out/demo/estimate.html --vae out/demo/vae.h5
$python - <<'EOF'
import h5py
metrics = h5py.File("out/demo/estimate.h5", "r")["metrics"].attrs
print(f"demo: estimate of the inferior infarct ({100 * metrics['truth_infarct_fraction']:.1f}% of the heart): "
      f"Dice {metrics['dice']:.3f}, RMSE {metrics['rmse']:.4f}, {metrics['evaluations']} evaluations, "
      f"{metrics['seconds_total']:.0f} s")
EOF
echo "demo: $((SECONDS - start)) s after the build; open out/demo/patient1.xdmf, out/demo/simulation.xdmf and" \
  "out/demo/estimate.xdmf in ParaView; figures in out/demo/*.png; the estimate's report: out/demo/estimate.html"
