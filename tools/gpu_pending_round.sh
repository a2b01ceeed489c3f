#!/usr/bin/env bash
# Kept on branch gpu-pending only; copy to build-dev/round9.sh next to the binaries it names.
# Device round 9 (for session 6): parity of branch gpu-pending (split rows with lanes adjacent,
# k-split dense tiles, the L1 gather path), then each against main's per-step kernel, same run.
#   bin/      = gpu-pending build (cardiobo, cardiobo_cuda_tests);  bin-main/ = main's cardiobo
mkdir -p /work && [ -e /work/main ] || ln -s "$PWD" /work/main
export LD_LIBRARY_PATH=$PWD/build-dev/bundle:/usr/local/cuda/lib64:$LD_LIBRARY_PATH
c=$PWD/build-dev/bin/cardiobo; main=$PWD/build-dev/bin-main/cardiobo
nvidia-smi --query-gpu=name,clocks.max.sm --format=csv,noheader
SECONDS=0
timeout 120 build-dev/bin/cardiobo_cuda_tests --gtest_filter='*CudaParity*:*CudaSnapshot*' > $OUT/cuda_tests.log 2>&1; echo "cuda tests rc $? in ${SECONDS}s"
grep -E "FAILED|PASSED|tests ran|Failure|Expected|Which is" $OUT/cuda_tests.log | head -20
small="1200x1 1200x5 1200x32 1200x64 1200x105 1200x256 1200x1024"
run() { # label binary kernel ms cases...
  local label=$1 bin=$2 k=$3 ms=$4; shift 4
  timeout 200 $bin bench simulate --device cuda --no-reference --step-kernel $k --cases "$@" --simulated-ms $ms --export /tmp/$label > /tmp/$label.log 2>&1 || { echo "$label rc $?"; tail -3 /tmp/$label.log; }
  cut -f1,6,7,8 /tmp/$label/cardiobo_results.tsv | grep -v "^case" | sed "s/^/$label\t/"
}
{
run main-step $main per-step 20 $small
run split $c per-step 20 $small
run gather $c gather 20 $small
run dense $c dense-tiles 20 1200x64 1200x105 1200x256 1200x1024
echo "elapsed ${SECONDS}s"
run gather250 $c gather 10 250000x1 250000x4 250000x16
run main-step250 $main per-step 10 250000x1 250000x4 250000x16
} > $OUT/paths.tsv 2>&1
sed 's/NVIDIA H[12]00[^,]*, float32, //' $OUT/paths.tsv
echo "elapsed ${SECONDS}s"
