#!/usr/bin/env bash
# Installs the Debian packages cardiobo needs (only those missing), then configures and builds
# into build/. Idempotent; run as root or with sudo available. Nothing is downloaded at build time.
#   tools/setup.sh            # Release build, CUDA when nvcc is found, MPI when found
#   CARDIOBO_CMAKE_ARGS="-DCARDIOBO_CUDA=OFF" tools/setup.sh
#   CARDIOBO_PARAVIEW=1 tools/setup.sh   # also ParaView (pvbatch) and xvfb: tools/render_xdmf.py
#                                        # and the test that opens every XDMF in ParaView
#   CARDIOBO_FUZZ=1 tools/setup.sh       # also clang and libFuzzer: tools/fuzz.sh
#   CARDIOBO_SLURM=1 tools/setup.sh      # also Slurm (slurmctld, slurmd, its client) and munge: the
#                                        # ctest label slurm, which starts a private cluster of its
#                                        # own; the install starts none of their services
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
slurm_services=(munge slurmd slurmctld)
if [[ ${CARDIOBO_SLURM:-0} == 1 ]]; then packages+=(slurmctld slurmd slurm-client munge); fi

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
  # Debian starts a package's services as it installs it; the slurm tests start daemons of their
  # own, and a munged or slurmd the install left running would serve nobody. policy-rc.d is how
  # Debian lets an installer say no (a container's own one is left as it is).
  policy=/usr/sbin/policy-rc.d
  if [[ ${CARDIOBO_SLURM:-0} == 1 && ! -e $policy ]]; then
    printf '#!/bin/sh\n# tools/setup.sh: no service starts while it installs Slurm\nexit 101\n' | "${sudo_cmd[@]}" tee "$policy" > /dev/null
    "${sudo_cmd[@]}" chmod 755 "$policy"
    trap '"${sudo_cmd[@]}" rm -f "$policy"' EXIT
  fi
  active_before=()
  if command -v systemctl > /dev/null; then
    for service in "${slurm_services[@]}"; do
      if systemctl is-active --quiet "$service" 2> /dev/null; then active_before+=("$service"); fi
    done
  fi
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
  # Whatever started regardless (a policy-rc.d of the machine's that allows it) is stopped, unless
  # it ran before: a site's own Slurm is not ours to stop.
  if command -v systemctl > /dev/null; then
    for service in "${slurm_services[@]}"; do
      if systemctl is-active --quiet "$service" 2> /dev/null && [[ " ${active_before[*]} " != *" $service "* ]]; then
        echo "setup: stopping $service, which its install started"
        "${sudo_cmd[@]}" systemctl stop "$service"
      fi
    done
  fi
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
