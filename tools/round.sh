#!/usr/bin/env bash
# One round of the paper's studies on whatever machine came (docs/study.md, "Studies in rounds"):
#   1. every CUDA test                     (cuda only)
#   2. bench simulate, and against an earlier binary when bin/cardiobo-baseline is there (cuda);
#      bench simulate --device cpu on the CPU
#   3. the study inputs                    (tools/study_inputs.sh)
#   4. the studies: synthetic27, mismatch27, ablation27, each resumed from its runs/
#   5. estimate (q = 1 and 5) and train timings
# A step whose result is already in out/ (restored with --restore) is skipped, a step that would
# not fit in the seconds left is put off to the next round, and a study cut off keeps its finished
# and checkpointed runs. After every step, and every minute during a study, what the round has
# produced is packed into the results folder, one archive per part, so that a round ended at any
# moment leaves what the next one (on this machine or another) restores:
#   round.tar.gz   logs, test reports, benchmark tables      inputs.tar.gz  hearts and VAEs
#   <study>.tar.gz a study's folder, runs/ included
#
#   tools/round.sh --device cuda --seconds 540 --results "$OUT" [--restore FOLDER_OF_ARCHIVES]
#   OMP_NUM_THREADS=2 tools/round.sh --device cpu --seconds 36000 --results out/round-results
# Run from a checkout (build/bin/cardiobo) or from a pack (tools/pack_round.sh: bin/ and lib/
# beside tools/, the variables for the relocated libraries set here). STUDIES="synthetic27"
# narrows step 4; ROUND_SKIP="cuda_tests bench" leaves steps out; CARDIOBO names another binary.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
device=cuda seconds=540 results= restore=
while [ $# -gt 0 ]; do
  case "$1" in
    --device) device=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --results) results=$2; shift 2 ;;
    --restore) restore=$2; shift 2 ;;
    -h|--help) sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "round: unknown argument '$1' (--device, --seconds, --results, --restore)" >&2; exit 2 ;;
  esac
done
case "$device" in cuda|cpu) ;; *) echo "round: --device $device: one of cuda, cpu" >&2; exit 2 ;; esac
[[ $seconds =~ ^[0-9]+$ ]] || { echo "round: --seconds $seconds: a whole number of seconds" >&2; exit 2; }
[ -n "$results" ] || { echo "round: --results FOLDER is required" >&2; exit 2; }
mkdir -p "$results" out/round
results=$(cd "$results" && pwd)
# Seconds since the epoch, not bash's SECONDS: the steps run in child shells under timeout.
deadline=$(($(date +%s) + seconds))
log=$root/out/round/round.log

if [ -d "$root/lib" ]; then
  # A pack: its libraries first, then the CUDA toolkit's (the node's own).
  cuda_lib=$(dirname "$(ls /usr/local/cuda/lib64/libcublas.so* 2>/dev/null | head -1)" 2>/dev/null)
  export LD_LIBRARY_PATH="$root/lib${cuda_lib:+:$cuda_lib}${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  export OMPI_MCA_mca_base_component_path=$root/lib/openmpi PMIX_MCA_mca_base_component_path=$root/lib/pmix
  export OPAL_PREFIX=$root CARDIOBO_SOURCE_DIR=$root
fi
export OMPI_MCA_ess_singleton_isolated=1 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
if [ -x "$root/bin/cardiobo" ]; then bin=$root/bin; else bin=$root/build/bin; fi
export CARDIOBO=${CARDIOBO:-$bin/cardiobo}
export PYTHON=${PYTHON:-python3}

say() { echo "round: $*" | tee -a "$log"; }
# The inputs this round's studies need are made: the full set covers the d = 2 one, never the
# mixed VAEs of synthetic27, territory27, blobs27 and their second seeds.
inputs_ready() {
  [ -f "out/$inputs_step.done" ] || { [ "$inputs_step" != inputs-mix ] && [ -f out/inputs.done ]; }
}
left() { echo $((deadline - $(date +%s))); }

# Writes ARCHIVE from the paths that exist, through a temporary, so that a round ended mid-write
# leaves the previous archive whole.
pack() {
  local archive=$results/$1; shift
  local present=()
  for path in "$@"; do [ -e "$path" ] && present+=("$path"); done
  [ ${#present[@]} -gt 0 ] || return 0
  tar -czf "$archive.part" "${present[@]}" 2>/dev/null && mv "$archive.part" "$archive"
}
pack_inputs() {
  inputs_ready || return 0
  pack inputs.tar.gz out/inputs*.done out/patient*/*.done \
    out/patient*/{heart,heart_fine,vae,vae_d5,vae_mix_d5}.h5 out/patient*/latent*.png
}
# The benchmark's exported problems (operators of 250 k nodes) stay behind; its tables are in bench.log.
pack_round() {
  tar -czf "$results/round.tar.gz.part" --exclude='out/round/bench/*.h5' out/round 2>/dev/null &&
    mv "$results/round.tar.gz.part" "$results/round.tar.gz"
}

# step NAME MIN_SECONDS COMMAND...: runs COMMAND under the time left unless NAME is done or fewer
# than MIN_SECONDS are left; NAME is done when COMMAND succeeds.
step() {
  local name=$1 needs=$2; shift 2
  if [ -f "out/round/$name.done" ]; then say "$name: done in an earlier round, skipped"; return 0; fi
  if [[ " ${ROUND_SKIP:-} " == *" $name "* ]]; then say "$name: skipped (ROUND_SKIP)"; return 0; fi
  if [ "$name" = studies ] || [ "$name" = timings ]; then
    inputs_ready || { say "$name: put off until the study inputs are done"; return 0; }
  fi
  if [ "$(left)" -lt "$needs" ]; then say "$name: put off ($(left) s left, needs ~$needs s)"; return 0; fi
  local began=$SECONDS status=0
  say "$name: started, $(left) s left"
  timeout "$(left)" bash -c '"$@"' "$name" "$@" >> "out/round/$name.log" 2>&1 || status=$?
  if [ $status -eq 0 ]; then
    touch "out/round/$name.done"; say "$name: done in $((SECONDS - began)) s"
  else
    say "$name: ended with status $status after $((SECONDS - began)) s (out/round/$name.log)"
  fi
  pack_round
}

if [ -n "$restore" ]; then
  for archive in "$restore"/*.tar.gz; do
    [ -f "$archive" ] && tar -xzf "$archive" -C "$root" && echo "round: restored $(basename "$archive")"
  done
fi
say "$(date -u +%FT%TZ) on $(hostname), device $device, ${seconds} s; $("$CARDIOBO" --version)"
[ "$device" = cpu ] || nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader >> "$log" 2>&1

cuda_tests() {
  local failed=0
  "$bin/cardiobo_cuda_tests" --gtest_output=xml:out/round/cuda_tests.xml || failed=1
  "$bin/cardiobo_backend_tests" --gtest_filter='*/cuda_*' --gtest_output=xml:out/round/backend_cuda_tests.xml || failed=1
  return $failed
}
bench() {
  mkdir -p out/round/bench
  if [ "$device" = cpu ]; then
    "$CARDIOBO" bench simulate --device cpu
    return
  fi
  CARDIOBO=$CARDIOBO CASES="1200x1 1200x64 1200x256 1200x1024 250000x1 250000x8 250000x16" \
    tools/bench_gpu.sh out/round/bench/torch || return
  if [ -x "$bin/cardiobo-baseline" ]; then
    A=$bin/cardiobo-baseline B=$CARDIOBO CASES="1200x1 1200x64 1200x256 1200x1024 250000x1 250000x8" \
      tools/bench_ab_gpu.sh out/round/bench/ab | tee out/round/bench/ab.txt || return
    # The verdict on the current binary: no case below 0.95 of the earlier one on this card.
    awk 'NF == 4 && $4 ~ /^[0-9.]+$/ { if ($4 < 0.95) slow = slow " " $1 " (" $4 ")" }
         END { print (slow ? "A/B: slower than 0.95 × the baseline:" slow : "A/B: no case slower than 0.95 × the baseline") }' \
      out/round/bench/ab.txt | tee -a "$log"
  fi
}
studies() {
  local study
  for study in ${STUDIES:-synthetic27 mismatch27 ablation27}; do
    [ -f "out/$study.done" ] && { echo "$study: finished in an earlier round"; continue; }
    [ "$(left)" -lt 60 ] && { echo "$study: put off, $(left) s left"; continue; }
    ( while sleep 60; do pack "$study.tar.gz" "out/$study" "out/$study.done"; done ) &
    local packer=$!
    local began=$SECONDS
    timeout "$(($(left) - 20))" "$CARDIOBO" experiment \
      "configs/experiments/$study.yaml" -o "out/$study" --device "$device" && touch "out/$study.done"
    echo "$study: $((SECONDS - began)) s in this round"
    kill "$packer" 2>/dev/null; wait "$packer" 2>/dev/null
    pack "$study.tar.gz" "out/$study" "out/$study.done"
    echo "$study: $(find "out/$study/runs" -name '*.h5' ! -name '*.checkpoint.h5' 2>/dev/null | wc -l) runs finished"
  done
  for study in ${STUDIES:-synthetic27 mismatch27 ablation27}; do [ -f "out/$study.done" ] || return 1; done
}
timings() {
  local heart=out/patient3/heart.h5 vae=out/patient3/vae.h5 folder=out/round/timings
  mkdir -p "$folder"
  "$CARDIOBO" synth "$heart" --infarct "segments=7,8 theta=0.5" --seed 4 -o "$folder/measured.h5" || return
  for q in 1 5; do
    rm -f "$folder/estimate_q$q.h5" "$folder/estimate_q$q.h5.checkpoint.h5"
    # estimate prints its wall time and where it went; no /usr/bin/time on a bare node
    "$CARDIOBO" estimate "$heart" "$vae" --ecg "$folder/measured.h5" --truth "$folder/measured.h5" --batch "$q" \
      --seed 5 --device "$device" -o "$folder/estimate_q$q.h5" || return
    "$CARDIOBO" info "$folder/estimate_q$q.h5"
  done
  if [ "$device" = cuda ]; then CARDIOBO=$CARDIOBO MEASURE_EPOCHS=3 tools/bench_train_gpu.sh "$folder/train"; fi
}

# ablation27 needs only the paper's d = 2 VAEs; a round of it alone trains no d = 5 ones. synthetic27,
# territory27 and blobs27 also need the d = 5 VAE of the mixed training set.
latent_dims=2 inputs_step=inputs-d2 mixture_dims=
for study in ${STUDIES:-synthetic27 mismatch27 ablation27}; do
  [ "$study" = ablation27 ] || { latent_dims="2 5" inputs_step=inputs; }
done
for study in ${STUDIES:-synthetic27 mismatch27 ablation27}; do
  case "$study" in synthetic27|territory27*|blobs27*) mixture_dims=5 inputs_step=inputs-mix ;; esac
done
export root device results deadline log bin inputs_step
export -f say left inputs_ready pack cuda_tests bench studies timings
[ "$device" = cpu ] || step cuda_tests 120 cuda_tests
step bench 150 bench
# On the CPU the VAE trainings (six; nine with the mixed set) run one thread each, as many at a time as there are threads.
input_jobs=1
if [ "$device" = cpu ]; then input_jobs=${OMP_NUM_THREADS:-$(nproc)}; [ "$input_jobs" -le 6 ] || input_jobs=6; fi
step "$inputs_step" 300 tools/study_inputs.sh --device "$device" --jobs "$input_jobs" --latent-dims "$latent_dims" \
  --mixture-dims "$mixture_dims"
[ -f "out/round/$inputs_step.done" ] && touch "out/$inputs_step.done"
pack_inputs
step studies 90 studies
step timings 60 timings
pack_round
say "round ended, $(left) s of ${seconds} left; archives in $results: $(cd "$results" && ls | tr '\n' ' ')"
