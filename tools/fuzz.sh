#!/usr/bin/env bash
# Fuzzes cardiobo's file and text readers (tests/fuzz) with libFuzzer + ASan + UBSan.
#   tools/fuzz.sh TARGET SECONDS     # one target (tests/fuzz/TARGET.cpp)
#   tools/fuzz.sh all SECONDS        # every target in turn, SECONDS each
#   tools/fuzz.sh TARGET 0           # build and make the corpus only
# Configures a clang build (CARDIOBO_FUZZ=ON, CUDA and MPI off) in $CARDIOBO_FUZZ_BUILD (default
# /tmp/cardiobo-fuzz) when it has none, builds the target and `cardiobo`, makes the seed corpus
# (tools/fuzz_corpus.sh) in $CARDIOBO_FUZZ_BUILD/corpus/TARGET, then runs the fuzzer; crash, leak,
# timeout and out-of-memory inputs land in $CARDIOBO_FUZZ_BUILD/findings/TARGET/. A finding, once
# fixed, goes into tests/data/fuzz/TARGET/ so that the replay test fuzz_replay.TARGET keeps it.
# CARDIOBO_FUZZ_ARGS: more libFuzzer flags, e.g. "-fork=1 -ignore_crashes=1" for hdf5_files, where
# libhdf5 itself (not instrumented, not ours to fix) crashes on some damaged files.
# Needs clang and libclang-rt-14-dev (CARDIOBO_FUZZ=1 tools/setup.sh installs them).
set -euo pipefail
cd "$(dirname "$0")/.."
[[ $# -eq 2 ]] || { echo "usage: $0 TARGET|all SECONDS" >&2; exit 2; }
requested=$1 seconds=$2
build=${CARDIOBO_FUZZ_BUILD:-/tmp/cardiobo-fuzz}
read -r -a targets <<<"$(sed -n 's/^set(CARDIOBO_FUZZ_TARGETS \(.*\))$/\1/p' tests/fuzz/CMakeLists.txt)"
if [[ $requested != all ]]; then
  [[ " ${targets[*]} " == *" $requested "* ]] || { echo "fuzz: no target '$requested' (${targets[*]})" >&2; exit 2; }
  targets=("$requested")
fi

if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCARDIOBO_FUZZ=ON -DCARDIOBO_TESTS=OFF -DCARDIOBO_CUDA=OFF -DCARDIOBO_MPI=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo
fi
cmake --build "$build" --target cardiobo "${targets[@]/#/fuzz_}" -- -j "${CARDIOBO_FUZZ_JOBS:-$(nproc)}"
tools/fuzz_corpus.sh "$build/bin/cardiobo" "$build/corpus"

# UBSan reports and goes on by default; stopping makes each report a finding of the fuzzer.
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
export OMP_NUM_THREADS=1
((seconds > 0)) || exit 0
status=0
for target in "${targets[@]}"; do
  findings=$build/findings/$target
  mkdir -p "$findings" "$build/logs"
  log=$build/logs/$target.log
  echo "fuzz: $target for ${seconds}s (log $log)"
  read -r -a extra <<<"${CARDIOBO_FUZZ_ARGS:-}"
  # libhdf5 leaks on some error paths of damaged files (a header it read for an H5Dopen2 or
  # H5Oopen that then fails, leaving no handle to close; seen with fast_unwind_on_malloc=0), and
  # such a leak would end each run, or each -fork job at its exit, early. And it asks malloc for
  # sizes read from a damaged header (2^40 bytes and more, in H5C_protect): glibc returns NULL and
  # libhdf5 reports an error, which ASan's default abort on such a request would hide.
  asan_options=${ASAN_OPTIONS:-}
  if [[ $target == hdf5_files ]]; then
    extra+=(-detect_leaks=0)
    asan_options=${ASAN_OPTIONS:-allocator_may_return_null=1:detect_leaks=0}
  fi
  # New inputs go to the first folder (the corpus); the seeds stay as they are.
  ASAN_OPTIONS=$asan_options "$build/bin/fuzz_$target" "$build/corpus/$target" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
    -artifact_prefix="$findings/" -print_final_stats=1 "${extra[@]}" >"$log" 2>&1 || status=1
  executed=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  coverage=$(grep -o 'cov: [0-9]* ft: [0-9]*' "$log" | tail -n 1 || true)
  found=$(find "$findings" -type f | wc -l)
  echo "fuzz: $target: ${executed:-?} executions, ${coverage:-no coverage line}, $found finding(s) in $findings"
done
exit "$status"
