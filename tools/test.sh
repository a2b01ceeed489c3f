#!/usr/bin/env bash
# Set-up (tools/setup.sh), then every test: ctest labels unit, regression, mpi, cuda, slurm. CUDA
# tests skip without a device; MPI tests run under mpirun -n 2 when MPI is built; the slurm test
# skips unless Slurm and munge are installed (CARDIOBO_SLURM=1 tools/test.sh installs them).
#   tools/test.sh              # everything
#   tools/test.sh -L unit      # extra arguments go to ctest
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" "$@"
