#!/usr/bin/env bash
# The GPU benchmark of VAE training (docs/vae.md "CUDA engine"): cardiobo's figures at the
# paper's scale (N = 1200, 120 k samples, batch 128, 85 epochs projected, d = 2), then the same
# network and data shape in PyTorch eager on the same card, with the ratio.
#
#   tools/bench_train_gpu.sh [OUTPUT_FOLDER]
#   CARDIOBO=build-cuda/bin/cardiobo MEASURE_EPOCHS=3 ACTIVATION=elu tools/bench_train_gpu.sh
set -euo pipefail
cardiobo=${CARDIOBO:-build/bin/cardiobo}
folder=${1:-$(mktemp -d)}
python=${PYTHON:-python3}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

"$cardiobo" bench train --device cuda --nodes "${NODES:-1200}" --samples "${SAMPLES:-120000}" \
  --epochs "${EPOCHS:-85}" --batch "${BATCH:-128}" --latent-dim "${LATENT_DIM:-2}" \
  --activation "${ACTIVATION:-sigmoid}" --likelihood "${LIKELIHOOD:-bernoulli}" \
  --measure-epochs "${MEASURE_EPOCHS:-2}" --export "$folder"
"$python" "$here/reference/vae_torch.py" "$folder"
