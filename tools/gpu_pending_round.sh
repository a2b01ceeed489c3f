#!/usr/bin/env bash
# Device round for branch gpu-pending (written in session 6, not yet run): the software-pipelined
# operator loads (sell_row_product_with) and the ECG record transposed on the device (store_sample):
# parity, then against main (build-dev/bin-prev) in one run, at 20 and 100 ms simulated.
#   build-dev/bin = this branch (cardiobo, cardiobo_cuda_tests), bin-prev = main cardiobo, bundle.
mkdir -p /work && [ -e /work/main ] || ln -s "$PWD" /work/main
export LD_LIBRARY_PATH=$PWD/build-dev/bundle:/usr/local/cuda/lib64:$LD_LIBRARY_PATH
new=$PWD/build-dev/bin/cardiobo; old=$PWD/build-dev/bin-prev/cardiobo
nvidia-smi --query-gpu=name,clocks.max.sm --format=csv,noheader
SECONDS=0
timeout 90 build-dev/bin/cardiobo_cuda_tests --gtest_filter='*CudaParity*:*CudaSnapshot*' > $OUT/cuda_tests.log 2>&1; echo "cuda tests rc $? in ${SECONDS}s"
grep -E "FAILED|PASSED|Failure" $OUT/cuda_tests.log | head -8
small="1200x1 1200x5 1200x32 1200x64 1200x105 1200x256 1200x1024"
run() { local label=$1 bin=$2 ms=$3; shift 3
  timeout 170 $bin bench simulate --device cuda --no-reference ${KERNEL:+--step-kernel $KERNEL} --cases "$@" --simulated-ms $ms 2>&1 | grep -E "^ +[0-9]+ +[0-9]+ " | sed "s/^/$label /" | tee -a $OUT/paths.txt; }
run old $old 20 $small
run new $new 20 $small
run new $new 100 1200x256 1200x1024
run old $old 100 1200x256 1200x1024
echo "elapsed ${SECONDS}s"
run new250 $new 10 250000x16
run old250 $old 10 250000x16
KERNEL=gather run new250-gather $new 10 250000x8
echo "elapsed ${SECONDS}s"
