#!/usr/bin/env bash
# `cmake --install` into a scratch prefix, then what a user does with it: the installed program
# runs (with its commit in --version) and writes a heart, the configs, tools, jobs and docs are in
# place, and examples/heart_summary builds against the installed library through
# find_package(cardiobo) and reads that heart.
# Usage: test_install.sh BUILD_DIR SOURCE_DIR SCRATCH_DIR
set -euo pipefail
build=${1:?usage: test_install.sh BUILD_DIR SOURCE_DIR SCRATCH_DIR}
source=${2:?usage}
scratch=${3:?usage}/install_test
rm -rf "$scratch"
mkdir -p "$scratch"
prefix=$scratch/prefix

cmake --install "$build" --prefix "$prefix" > "$scratch/install.log"
"$prefix/bin/cardiobo" --version | tee "$scratch/version.txt"
grep -q "(commit [0-9a-f]" "$scratch/version.txt" || { echo "test_install: --version names no commit"; exit 1; }
for installed in share/cardiobo/configs/simulation.yaml share/cardiobo/configs/hearts/patient1.yaml \
                 share/cardiobo/tools/plot_ecg.py share/cardiobo/jobs/estimate.slurm \
                 share/doc/cardiobo/README.md share/doc/cardiobo/LICENSE share/doc/cardiobo/CITATION.cff \
                 share/doc/cardiobo/ecg-import.md include/cardiobo/inference/estimator.hpp \
                 lib/cmake/cardiobo/cardioboConfig.cmake; do
  [ -e "$prefix/$installed" ] || { echo "test_install: $installed not installed"; exit 1; }
done
[ -x "$prefix/share/cardiobo/tools/demo.sh" ] || { echo "test_install: tools lost their execute bit"; exit 1; }

generator=()
command -v ninja > /dev/null && generator=(-G Ninja)
cmake -S "$source/examples/heart_summary" -B "$scratch/example" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_PREFIX_PATH="$prefix" > "$scratch/configure.log" || { cat "$scratch/configure.log"; exit 1; }
cmake --build "$scratch/example" > "$scratch/build.log" || { cat "$scratch/build.log"; exit 1; }

"$prefix/bin/cardiobo" geometry -q --nodes 400 -o "$scratch/heart.h5"
"$scratch/example/heart_summary" "$scratch/heart.h5" "segments=7,8" | tee "$scratch/summary.txt"
grep -q "^segment 7: [1-9][0-9]* of" "$scratch/summary.txt" || { echo "test_install: no infarct in segment 7"; exit 1; }
grep -q "^segment 8: [1-9][0-9]* of" "$scratch/summary.txt" || { echo "test_install: no infarct in segment 8"; exit 1; }
if grep -qE "^segment (1|2|3|4|5|6|9|1[0-8]):" "$scratch/summary.txt"; then
  echo "test_install: the infarct reached a segment it was not planted in"
  exit 1
fi
echo "test_install: ok"
