#!/usr/bin/env bash
# Set-up (tools/setup.sh), then every test: ctest labels unit, regression, mpi, cuda. CUDA tests
# skip without a device; MPI tests run under mpirun -n 2 when MPI is built.
#   tools/test.sh              # everything
#   tools/test.sh -L unit      # extra arguments go to ctest
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" "$@"
