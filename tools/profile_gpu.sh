#!/usr/bin/env bash
# Nsight Compute on one launch of the CUDA simulator's step kernel for one benchmark case, and the
# figures docs/performance.md quotes from it (duration, cycles, L1/TEX, L2 and DRAM throughput and hit rates,
# occupancy, eligible warps). The launch is taken from the warm-up run, after LAUNCH_SKIP launches.
#
#   tools/profile_gpu.sh CASE [STEP_KERNEL] [OUTPUT_FOLDER]
#   CARDIOBO=build-cuda/bin/cardiobo tools/profile_gpu.sh 250000x16
#   CARDIOBO=build-cuda/bin/cardiobo LAUNCH_SKIP=5 tools/profile_gpu.sh 1200x5 resident /tmp/ncu
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: tools/profile_gpu.sh CASE [STEP_KERNEL] [OUTPUT_FOLDER]  (CASE as for bench simulate: NODESxFIELDS)" >&2
  exit 2
fi
case_spec=$1
kernel=${2:-auto}
folder=${3:-$(mktemp -d)}
cardiobo=${CARDIOBO:-build/bin/cardiobo}
command -v ncu > /dev/null || { echo "tools/profile_gpu.sh: ncu (Nsight Compute) is not on PATH" >&2; exit 1; }
mkdir -p "$folder"
report="$folder/step_${case_spec}_${kernel}"
ncu --section SpeedOfLight --section Occupancy --section LaunchStats --section SchedulerStats --section WarpStateStats \
  --section MemoryWorkloadAnalysis -k regex:euler --launch-skip "${LAUNCH_SKIP:-100}" --launch-count 1 -f -o "$report" \
  "$cardiobo" bench simulate --device cuda --no-reference --step-kernel "$kernel" --cases "$case_spec" \
  --simulated-ms "${SIMULATED_MS:-10}" > "$folder/ncu_${case_spec}_${kernel}.log" 2>&1
ncu -i "$report.ncu-rep" --page details > "$report.txt"
echo "$case_spec, --step-kernel $kernel: $(grep -m1 -oE '[a-z_]+euler[a-z_]*<[^>]*>' "$report.txt" || echo 'kernel name not found')"
grep -E "SM Frequency|Elapsed Cycles|Duration|DRAM Throughput|L1/TEX Cache Throughput|L2 Cache Throughput|Issue Slots Busy|Registers Per Thread|Dynamic Shared Memory Per Block|Block Limit (Registers|Shared Mem)|Theoretical Occupancy|Achieved Occupancy|Eligible Warps Per Scheduler|No Eligible|Waves Per SM|L1/TEX Hit Rate|L2 Hit Rate|Mem Busy|Max Bandwidth|Mem Pipes Busy|Warp Cycles Per Issued Instruction" \
  "$report.txt"
