#!/bin/sh
# The layering rule of docs/architecture.md ("The rooms": which folder may include which),
# checked on the sources:
#   io       src/core and the core headers (include/cardiobo/*.hpp) include no io header
#            (cardiobo/io/*, src/io's private io/*) and no file-format library (HDF5, yaml-cpp);
#   cuda     src/core never asks whether CUDA is built (CARDIOBO_HAVE_CUDA): backends are chosen
#            at run time behind the interfaces of backend.hpp;
#   backends src/core includes no backend folder (cuda/*, cpu/*).
# Usage: check_layering.sh SOURCE_DIR io|cuda|backends. Prints each offending line; exit 1 if any.
set -u
root=${1:?usage: check_layering.sh SOURCE_DIR io|cuda|backends}
check=${2:?usage: check_layering.sh SOURCE_DIR io|cuda|backends}
cd "$root" || exit 2
core_headers=$(ls include/cardiobo/*.hpp)
case "$check" in
  io)
    found=$(grep -nE '^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"]((cardiobo/)?io/|hdf5|H5[A-Za-z]*\.h|yaml-cpp/)' \
              src/core/* $core_headers)
    what="core includes an io header or a file-format library (move the call to src/io, or the type to a core header)" ;;
  cuda)
    found=$(grep -n 'CARDIOBO_HAVE_CUDA' src/core/*)
    what="src/core tests CARDIOBO_HAVE_CUDA (choose the backend at run time, behind backend.hpp)" ;;
  backends)
    found=$(grep -nE '^[[:space:]]*#[[:space:]]*include[[:space:]]*"(cuda|cpu)/' src/core/*)
    what="src/core includes a backend's private header (src/cuda, src/cpu)" ;;
  *)
    echo "check_layering.sh: unknown check '$check' (io, cuda, backends)" >&2
    exit 2 ;;
esac
if [ -n "$found" ]; then
  echo "layering ($check): $what:"
  echo "$found"
  exit 1
fi
echo "layering ($check): ok"
