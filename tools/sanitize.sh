#!/usr/bin/env bash
# Builds cardiobo and its tests with AddressSanitizer + UndefinedBehaviorSanitizer (gcc) and runs
# the unit and regression tests under them; any report fails its test.
#   tools/sanitize.sh                          # ctest -L 'unit|regression'
#   CARDIOBO_SANITIZE_LABELS=unit tools/sanitize.sh
# Build folder: $CARDIOBO_SANITIZE_BUILD (default /tmp/cardiobo-sanitize); RelWithDebInfo, CUDA off.
# MPI off: the mpi label is not run here, and Open MPI's initialisation keeps allocations to the
# end of the process that LeakSanitizer would report in every test that starts cardiobo.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${CARDIOBO_SANITIZE_BUILD:-/tmp/cardiobo-sanitize}
labels=${CARDIOBO_SANITIZE_LABELS:-unit|regression}
flags="-fsanitize=address,undefined -fno-omit-frame-pointer"

if [[ ! -f $build/CMakeCache.txt ]]; then
  generator=()
  if command -v ninja >/dev/null; then generator=(-G Ninja); fi
  cmake -S . -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCARDIOBO_CUDA=OFF -DCARDIOBO_MPI=OFF \
    -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined"
fi
cmake --build "$build" -j "${CARDIOBO_SANITIZE_JOBS:-$(nproc)}"

# halt_on_error: a UBSan report ends the process (a failed test) instead of scrolling by;
# exitcode: an ASan or leak report is a non-zero exit even from a test that then passed.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:print_stacktrace=1:detect_leaks=1:exitcode=23}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
log=$build/sanitize-ctest.log
status=0
# Not install.find_package_example: the example project it builds on the installed (instrumented)
# library is compiled without the sanitizer flags, so its link fails for want of the ASan runtime.
ctest --test-dir "$build" -L "$labels" -E '^install\.find_package_example$' -j "$(nproc)" --output-on-failure \
  --timeout 3000 >"$log" 2>&1 || status=$?
reports=$(grep -cE '^(==[0-9]+==ERROR: (Address|Leak)Sanitizer|.*runtime error:)' "$log" || true)
echo "sanitize: $(grep -E 'tests passed|tests failed' "$log" | tail -n 1); $reports sanitizer report(s); log $log"
exit "$status"
