#!/usr/bin/env bash
# Set-up (tools/setup.sh), then the main job on the embedded default, patient1: geometry, the
# forward model's operators, and a simulation of a healthy heart and an anteroseptal infarct, with
# the 12-lead ECG and the activation map as PNG. Everything lands in out/ (HDF5 + XDMF for ParaView).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
mkdir -p out
cardiobo=build/bin/cardiobo
$cardiobo geometry -o out/patient1.h5
$cardiobo prepare out/patient1.h5
$cardiobo simulate out/patient1.h5 --infarct "segments=7,8 theta=0.5" --infarct "segments=1 theta=0.15" -o out/simulation.h5
$cardiobo info out/simulation.h5
/usr/bin/python3 tools/plot_ecg.py out/simulation.h5 --field 0 --compare out/simulation.h5 --compare-field 1 -o out/ecg12.png
/usr/bin/python3 tools/plot_field.py out/simulation.h5 --quantity activation --field 0 -o out/activation.png
echo "demo: open out/patient1.xdmf and out/simulation.xdmf in ParaView; figures in out/*.png"
