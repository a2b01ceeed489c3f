#!/usr/bin/env bash
# A test binary copied away from its build (as tools/pack_round.sh does) reads the repository files
# from CARDIOBO_SOURCE_DIR: a copy of them there is used (a damaged copy makes the test fail), and
# a folder without them is one line naming the variable and exit 1, before any test runs.
#   test_binaries_travel.sh UNIT_TEST_BINARY SOURCE_DIR SCRATCH
set -euo pipefail
binary=$1 source=$2 scratch=$3/binaries_travel
rm -rf "$scratch"; mkdir -p "$scratch/copy/bin"
cp "$binary" "$scratch/copy/bin/"
cp -r "$source/configs" "$scratch/copy/"
copied=$scratch/copy/bin/$(basename "$binary")
test_name=ConfigGeometry.ShippedConfigsReadEveryKeyAndDiffer

CARDIOBO_SOURCE_DIR=$scratch/copy "$copied" --gtest_filter=$test_name > "$scratch/copy.log" 2>&1 ||
  { cat "$scratch/copy.log"; echo "FAIL: the copied binary failed on a whole copy of the configs"; exit 1; }
grep -q "1 test.*PASSED\|PASSED.*1 test" "$scratch/copy.log" || { cat "$scratch/copy.log"; echo "FAIL: $test_name did not run"; exit 1; }

sed -i 's/^\(\s*nodes:\).*/\1 many/' "$scratch/copy/configs/hearts/patient1.yaml"
if CARDIOBO_SOURCE_DIR=$scratch/copy "$copied" --gtest_filter=$test_name > "$scratch/damaged.log" 2>&1; then
  echo "FAIL: a damaged configs/hearts/patient1.yaml under CARDIOBO_SOURCE_DIR was not read"; exit 1
fi

status=0
CARDIOBO_SOURCE_DIR=$scratch/none "$copied" > "$scratch/none.log" 2>&1 || status=$?
[ $status -eq 1 ] || { cat "$scratch/none.log"; echo "FAIL: exit $status without the repository files"; exit 1; }
lines=$(grep -c "set CARDIOBO_SOURCE_DIR" "$scratch/none.log" || true)
[ "$lines" -eq 1 ] || { cat "$scratch/none.log"; echo "FAIL: $lines lines naming CARDIOBO_SOURCE_DIR"; exit 1; }
grep -q "\[ RUN" "$scratch/none.log" && { cat "$scratch/none.log"; echo "FAIL: tests ran without the repository files"; exit 1; }
echo "binaries travel: a copy reads CARDIOBO_SOURCE_DIR; without the files, one line and exit 1"
