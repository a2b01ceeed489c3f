#!/usr/bin/env bash
# tools/round.sh on the CPU at CI size (ctest jobs.round_resumes_on_another_machine): a round with
# too few seconds puts every step off and still leaves its log archive (the default studies need
# the mixed set's VAEs too; mismatch27 alone the d = 2 and 5 ones; ablation27 alone the d = 2 ones,
# each an inputs step of its own); a round whose study inputs
# are done runs a tiny study to the end and packs it; a second round on "another machine" (a fresh
# copy of the tree) restores the archives and skips every step. About 15 s on two cores.
#   tests/jobs/test_round.sh build/bin/cardiobo SCRATCH_DIR
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 CARDIOBO SCRATCH_DIR" >&2; exit 2; }
root=$(cd "$(dirname "$0")/../.." && pwd)
cardiobo=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
scratch=$2/round
rm -rf "$scratch"
mkdir -p "$scratch"

fail() { echo "FAIL: $*" >&2; exit 1; }
# A machine's copy of the tree: the tools and configs, the study's inputs under out/ when asked.
machine() {
  local tree=$scratch/$1
  mkdir -p "$tree"
  cp -r "$root/tools" "$root/configs" "$tree/"
  cat > "$tree/configs/experiments/tiny.yaml" <<'YAML'
name: tiny
snr_db: 20
seed: 3
batch: 1
reference: bo
simulation: {time: {duration_ms: 40}}
hearts:
  - {name: small, heart: ../../out/tiny-inputs/heart.h5, vae: ../../out/tiny-inputs/vae.h5}
cases:
  list: [{id: lateral, heart: small, segments: [5, 6, 11, 12]}]
methods:
  - {name: bo, kind: bo-vae, acquisition: ei-post1, budget: 8}
  - {name: fs, kind: fs, budget: 40}
YAML
  echo "$tree"
}
log_has() { grep -q -- "$2" "$1/out/round/round.log" || { cat "$1/out/round/round.log"; fail "no '$2' in the round's log"; }; }

# 1. Too few seconds: every step put off, the log archived all the same.
first=$(machine first)
CARDIOBO=$cardiobo bash "$first/tools/round.sh" --device cpu --seconds 20 --results "$scratch/results1" > /dev/null
log_has "$first" "bench: put off"
log_has "$first" "inputs-mix: put off"
log_has "$first" "studies: put off until the study inputs are done"
# (listings into variables: under pipefail, grep -q ending a pipe early fails tar with SIGPIPE)
listing=$(tar -tzf "$scratch/results1/round.tar.gz")
grep -q "out/round/round.log" <<< "$listing" || fail "round.tar.gz lacks the log"
# A round of ablation27 alone asks for the d = 2 VAEs only, a step of its own.
CARDIOBO=$cardiobo STUDIES=ablation27 bash "$first/tools/round.sh" --device cpu --seconds 20 --results "$scratch/results1" > /dev/null
log_has "$first" "inputs-d2: put off"
CARDIOBO=$cardiobo STUDIES=mismatch27 bash "$first/tools/round.sh" --device cpu --seconds 20 --results "$scratch/results1" > /dev/null
log_has "$first" "inputs: put off"

# 2. The inputs done (made here quickly), the bench left out: the study runs to the end and is packed.
second=$(machine second)
mkdir -p "$second/out/tiny-inputs" "$second/out/round"
(cd "$second/out/tiny-inputs" &&
  "$cardiobo" geometry -q --nodes 400 -o heart.h5 &&
  "$cardiobo" prepare -q heart.h5 --set conductivity.calibrate=false &&
  "$cardiobo" dataset -q heart.h5 -o train.h5 --samples 300 --seed 2 &&
  "$cardiobo" train -q heart.h5 train.h5 -o vae.h5 --epochs 2 --hidden 32 --seed 3)
touch "$second/out/inputs.done" "$second/out/round/inputs.done"
CARDIOBO=$cardiobo STUDIES=tiny ROUND_SKIP="bench timings" \
  bash "$second/tools/round.sh" --device cpu --seconds 300 --results "$scratch/results2" > /dev/null
log_has "$second" "studies: done in"
[ -f "$second/out/tiny.done" ] || fail "the tiny study did not finish"
listing=$(tar -tzf "$scratch/results2/tiny.tar.gz")
grep -q "out/tiny/results.csv" <<< "$listing" || fail "tiny.tar.gz lacks results.csv"
grep -q "out/tiny/runs/lateral/fs.h5" <<< "$listing" || fail "tiny.tar.gz lacks the runs"

# 3. Another machine, restored from the archives: nothing is done again.
third=$(machine third)
CARDIOBO=$cardiobo STUDIES=tiny ROUND_SKIP="bench timings" \
  bash "$third/tools/round.sh" --device cpu --seconds 300 --results "$scratch/results3" --restore "$scratch/results2" > /dev/null
log_has "$third" "inputs: done in an earlier round, skipped"
log_has "$third" "studies: done in an earlier round, skipped"
cmp -s "$second/out/tiny/results.csv" "$third/out/tiny/results.csv" || fail "the restored results.csv differs"
echo "round: put off, ran a study to the end, restored elsewhere and skipped"
