#!/usr/bin/env bash
# Installs the Debian packages cardiobo needs (only those missing), then configures and builds
# into build/. Idempotent; run as root or with sudo available. Nothing is downloaded at build time.
#   tools/setup.sh            # Release build, CUDA when nvcc is found, MPI when found
#   CARDIOBO_CMAKE_ARGS="-DCARDIOBO_CUDA=OFF" tools/setup.sh
#   CARDIOBO_PARAVIEW=1 tools/setup.sh   # also ParaView (pvbatch) and xvfb: tools/render_xdmf.py
#                                        # and the test that opens every XDMF in ParaView
#   CARDIOBO_FUZZ=1 tools/setup.sh       # also clang and libFuzzer: tools/fuzz.sh
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libhdf5-dev libyaml-cpp-dev libcli11-dev libspdlog-dev libfmt-dev
  libnanoflann-dev libnlopt-cxx-dev libgtest-dev libgmock-dev
  libopenmpi-dev openmpi-bin
  python3 python3-h5py python3-numpy python3-matplotlib
)
if [[ ${CARDIOBO_PARAVIEW:-0} == 1 ]]; then packages+=(python3-paraview xvfb xauth); fi
if [[ ${CARDIOBO_FUZZ:-0} == 1 ]]; then packages+=(clang libclang-rt-14-dev); fi

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done

if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  if [[ $(id -u) -eq 0 ]]; then
    sudo_cmd=()
  elif command -v sudo >/dev/null; then
    sudo_cmd=(sudo)
  else
    echo "setup: need root or sudo to install: ${missing[*]}" >&2
    exit 1
  fi
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#packages[@]} Debian packages present"
fi

generator=()
if command -v ninja >/dev/null; then generator=(-G Ninja); fi
if [[ ! -f build/CMakeCache.txt ]]; then
  # shellcheck disable=SC2086
  cmake -S . -B build "${generator[@]}" -DCMAKE_BUILD_TYPE=Release ${CARDIOBO_CMAKE_ARGS:-}
fi
cmake --build build -j "$(nproc)"
echo "setup: built $(build/bin/cardiobo --version)"
