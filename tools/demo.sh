#!/usr/bin/env bash
# Set-up (tools/setup.sh), then the main job on the embedded default: patient1's geometry into
# out/ (HDF5 + XDMF for ParaView), described by `cardiobo info`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
mkdir -p out
build/bin/cardiobo geometry -o out/patient1.h5
build/bin/cardiobo info out/patient1.h5
echo "demo: open out/patient1.xdmf in ParaView"
