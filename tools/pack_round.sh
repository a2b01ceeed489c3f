#!/usr/bin/env bash
# Packs what a bare GPU node needs for tools/round.sh into one archive: the CUDA build's cardiobo
# and CUDA test binaries, the shared libraries that are neither the C/C++ runtime nor the NVIDIA
# driver's nor the CUDA toolkit's, Open MPI's and PMIx's run-time components (with their own
# libraries), and the repository files a round reads (configs, tools). On the node:
#   tar -xzf round.tar.gz && round/tools/round.sh --device cuda --seconds 540 --results DIR
# round.sh finds bin/ and lib/ beside its tools/ and sets the variables a relocated Open MPI needs.
#   tools/pack_round.sh [BUILD_FOLDER] [ARCHIVE] [--baseline EARLIER_CARDIOBO]
# BUILD_FOLDER defaults to build/ (a -DCARDIOBO_CUDA=ON build), ARCHIVE to build/round.tar.gz.
# --baseline puts an earlier cardiobo binary beside the current one as bin/cardiobo-baseline:
# round.sh then benchmarks the two on the same card (tools/bench_ab_gpu.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
build=build archive=build/round.tar.gz baseline= positional=()
while [ $# -gt 0 ]; do
  case "$1" in
    --baseline) baseline=$2; shift 2 ;;
    --baseline=*) baseline=${1#--baseline=}; shift ;;
    -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) positional+=("$1"); shift ;;
  esac
done
[ ${#positional[@]} -ge 1 ] && build=${positional[0]}
[ ${#positional[@]} -ge 2 ] && archive=${positional[1]}
limit_mib=${PACK_LIMIT_MIB:-40}

fail() { echo "pack_round: $*" >&2; exit 1; }
binaries=("$build/bin/cardiobo" "$build/bin/cardiobo_cuda_tests" "$build/bin/cardiobo_backend_tests")
for binary in "${binaries[@]}"; do
  [ -x "$binary" ] || fail "$binary: not built (cmake -S . -B $build -DCARDIOBO_CUDA=ON && cmake --build $build)"
done
[ -z "$baseline" ] || [ -x "$baseline" ] || fail "--baseline $baseline: not an executable"

stage=$(mktemp -d)
trap 'rm -rf "$stage"' EXIT
root=$stage/round
mkdir -p "$root/bin" "$root/lib"
cp "${binaries[@]}" "$root/bin/"
[ -z "$baseline" ] || cp "$baseline" "$root/bin/cardiobo-baseline"

# Open MPI opens its components with dlopen, so ldd of cardiobo does not see them: they travel in
# their own folders, and round.sh points OMPI_MCA_mca_base_component_path and
# PMIX_MCA_mca_base_component_path at them.
ompi_components=$(dirname "$(find /usr/lib -path '*openmpi*/mca_ess_singleton.so' -print -quit)")
pmix_components=$(dirname "$(find /usr/lib -path '*pmix*/pmix_mca_*.so' -print -quit)")
[ -d "$ompi_components" ] || fail "no Open MPI component folder (mca_ess_singleton.so) under /usr/lib"
mkdir -p "$root/lib/openmpi" "$root/lib/pmix"
cp -L "$ompi_components"/*.so "$root/lib/openmpi/"
[ -f "$pmix_components/pmix_mca_prm_default.so" ] && cp -L "$pmix_components"/*.so "$root/lib/pmix/"
# Components for fabrics a one-node round never uses pull in large libraries (UCX, libfabric,
# verbs, PSM2); without them Open MPI skips those components and uses shared memory and TCP.
rm -f "$root"/lib/openmpi/mca_{btl_openib,btl_ofi,btl_usnic,btl_uct,mtl_ofi,mtl_psm,mtl_psm2,pml_ucx,osc_ucx,spml_ucx,atomic_ucx,common_ucx,coll_hcoll,coll_fca,fcoll_*}.so

runtime='^(linux-vdso|ld-linux|libc\.so|libm\.so|libpthread|libdl\.so|librt\.so|libresolv|libstdc\+\+|libgcc_s)'
cuda='^(libcuda\.so|libnvidia|libcudart|libcublas|libcublasLt|libcusparse|libcusolver|libcufft|libcurand|libnvJitLink|libnvrtc|libnccl|libcupti)'
for object in "$root"/bin/* "$root"/lib/openmpi/*.so "$root"/lib/pmix/*.so; do
  ldd "$object" 2>/dev/null | awk '/=> \//{print $1, $3}' | while read -r name path; do
    [[ $name =~ $runtime || $name =~ $cuda ]] && continue
    [ -e "$root/lib/$name" ] || cp -L "$path" "$root/lib/$name"
  done
done
missing=$(for object in "$root"/bin/*; do
  LD_LIBRARY_PATH=$root/lib ldd "$object" | grep 'not found' | grep -vE 'libcuda|libcu|libnv' || true
done)
[ -z "$missing" ] || fail "libraries not found for the pack: $missing"

cp -r configs tools "$root/"
rm -rf "$root"/tools/__pycache__ "$root"/tools/reference/__pycache__
git rev-parse HEAD > "$root/COMMIT" 2>/dev/null || echo unknown > "$root/COMMIT"
"$build/bin/cardiobo" --version > "$root/VERSION"

mkdir -p "$(dirname "$archive")"
tar -czf "$archive.tmp" -C "$stage" round
mv "$archive.tmp" "$archive"
size_mib=$(( $(stat -c %s "$archive") / 1048576 ))
echo "pack_round: $archive, ${size_mib} MiB ($(cat "$root/VERSION"); $(ls "$root/lib" | wc -l) libraries, \
$(ls "$root/lib/openmpi" | wc -l) Open MPI components)"
[ "$size_mib" -le "$limit_mib" ] || fail "$archive is ${size_mib} MiB, over the ${limit_mib} MiB a lease can carry"
