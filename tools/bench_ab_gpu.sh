#!/usr/bin/env bash
# Two cardiobo binaries on the same GPU, interleaved (A, B, A, B): the cardiobo half of
# tools/bench_gpu.sh for each, so that a change is judged against the binary before it on one card
# in one command (docs/performance.md, "How it is measured"). Prints each run's table and, per
# case, B's node-steps/s over A's (the best of its runs on each side).
#
#   A=old/bin/cardiobo B=build/bin/cardiobo tools/bench_ab_gpu.sh [OUTPUT_FOLDER]
#   CASES="1200x256 250000x8" SIMULATED_MS=20 ROUNDS=2 A=... B=... tools/bench_ab_gpu.sh
set -euo pipefail
: "${A:?set A to the reference binary}" "${B:?set B to the binary under test}"
folder=${1:-$(mktemp -d)}
cases=${CASES:-"1200x1 1200x64 1200x256 1200x1024 250000x1 250000x8 250000x32"}
mkdir -p "$folder"
for round in $(seq "${ROUNDS:-2}"); do
  for side in A B; do
    binary=${!side}
    # shellcheck disable=SC2086  # the cases are separate arguments
    "$binary" bench simulate --device cuda --no-reference --cases $cases --simulated-ms "${SIMULATED_MS:-20}" \
      > "$folder/$side-$round.log"
    cat "$folder/$side-$round.log"
  done
done
python3 - "$folder" "${ROUNDS:-2}" <<'PY'
import sys
folder, rounds = sys.argv[1], int(sys.argv[2])
best = {}
for side in "AB":
    for r in range(1, rounds + 1):
        for line in open(f"{folder}/{side}-{r}.log"):
            # table rows: nodes fields nnz/row steps seconds node-steps/s ...
            words = line.split()
            if len(words) > 5 and words[0].isdigit() and words[1].isdigit():
                key = (side, f"{words[0]}x{words[1]}")
                best[key] = max(best.get(key, 0.0), float(words[5]))
print(f"{'case':>14} {'A node-steps/s':>15} {'B node-steps/s':>15} {'B / A':>7}")
for (side, case) in sorted(best):
    if side == "A":
        a, b = best[("A", case)], best[("B", case)]
        print(f"{case:>14} {a:15.3g} {b:15.3g} {b / a:7.3f}")
PY
