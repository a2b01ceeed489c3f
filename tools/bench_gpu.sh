#!/usr/bin/env bash
# The GPU benchmark of the ensemble simulator (docs/performance.md): cardiobo's figures
# with their rooflines, then the same cases in PyTorch on the same card, with the ratio.
#
#   tools/bench_gpu.sh [OUTPUT_FOLDER]
#   CARDIOBO=build-cuda/bin/cardiobo CASES="1200x256 250000x1" SIMULATED_MS=50 tools/bench_gpu.sh
set -euo pipefail
cardiobo=${CARDIOBO:-build/bin/cardiobo}
folder=${1:-$(mktemp -d)}
cases=${CASES:-"1200x1 1200x64 1200x105 1200x256 1200x1024 250000x1 250000x4 250000x16"}
python=${PYTHON:-python3}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

# shellcheck disable=SC2086  # the cases are separate arguments
"$cardiobo" bench simulate --device cuda --no-reference --cases $cases --simulated-ms "${SIMULATED_MS:-50}" \
  --export "$folder"
"$python" "$here/reference/ap_torch.py" "$folder"
