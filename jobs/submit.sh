#!/bin/bash
# Submits one stage (jobs/STAGE.slurm) with sbatch, as an array of one task per item of its list
# (the patients, cases, measurements or studies the job will find, counted the way it counts
# them), with CARDIOBO_GPUS GPUs per task for train, estimate and experiment. Prints the job id,
# for the next stage's --dependency; the options after STAGE go to sbatch and override the
# script's headers, an --array among them this one's.
#   jobs/submit.sh STAGE [SBATCH OPTION...]
#   geo=$(jobs/submit.sh geometry)
#   jobs/submit.sh train --dependency=afterok:$geo          # one GPU per task
#   CARDIOBO_GPUS=0 jobs/submit.sh train --dependency=afterok:$geo   # a CPU-only partition
# Variables: those of the jobs (jobs/README.md), which sbatch passes on to them, and
#   CARDIOBO_GPUS  GPUs per task of train, estimate and experiment (default: 1); 0: none asked
#                  for, and every command of every stage runs with --device cpu (unless
#                  CARDIOBO_DEVICE says otherwise)
set -euo pipefail

usage() {
  echo "usage: jobs/submit.sh STAGE [SBATCH OPTION...]; STAGE: geometry, prepare, train, synth, estimate or experiment" >&2
  exit 2
}
[ $# -ge 1 ] || usage
stage=$1
shift
case $stage in
  geometry | prepare | train | synth | estimate | experiment) ;;
  -h | --help) usage ;;
  *) echo "jobs/submit.sh: $stage: not a stage; one of geometry, prepare, train, synth, estimate, experiment" >&2 && exit 2 ;;
esac
script=jobs/submit.sh submitting=1
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/common.sh" "$stage"
command -v sbatch > /dev/null || die "sbatch: not found (without SLURM, run the stage itself: bash jobs/$stage.slurm)"

case $stage in
  geometry | prepare | train) count=${#patients[@]} what=CARDIOBO_PATIENTS ;;
  synth) count=${#infarcts[@]} what=CARDIOBO_INFARCTS ;;
  estimate)
    if [ -n "${CARDIOBO_ECGS:-}" ]; then
      read -ra ecgs <<< "$CARDIOBO_ECGS"
      count=${#ecgs[@]} what=CARDIOBO_ECGS
    else
      # The cases synth will have made by the time this job starts: those of CARDIOBO_INFARCTS,
      # or more where the folder already holds more.
      count=${#infarcts[@]} what=CARDIOBO_INFARCTS
      for ((k = count; ; k++)); do [ -d "$cases/case$k" ] || break; done
      if [ "$k" -gt "$count" ]; then count=$k what="the cases of $cases"; fi
    fi
    ;;
  experiment) count=${#studies[@]} what=CARDIOBO_STUDIES ;;
esac
[ "$count" -gt 0 ] || die "$what: empty"

options=(--parsable)
array="0-$((count - 1)) ($count of $what)"
for option in "$@"; do
  case $option in --array* | -a*) array="as given" ;; esac
done
[ "$array" = "as given" ] || options+=(--array=0-$((count - 1)))
gpus=${gpus:-1}
case $stage in train | estimate | experiment)
  if [ "$gpus" -gt 0 ]; then options+=(--gpus-per-task="$gpus"); fi
  ;;
esac
# The job finds common.sh through CARDIOBO_ROOT wherever sbatch was called from; CARDIOBO_GPUS=0
# reaches it (sbatch passes the environment on) and makes its commands --device cpu.
export CARDIOBO_ROOT=$root

errors=$(mktemp)
trap 'rm -f "$errors"' EXIT
status=0
id=$(sbatch "${options[@]}" "$@" "$root/jobs/$stage.slurm" 2> "$errors") || status=$?
cat "$errors" >&2
id=${id%%;*}
if [ -z "$id" ] && [ "$status" -eq 0 ]; then
  # --test-only: sbatch said on stderr when the job would start, and submitted nothing.
  exit 0
elif [ -z "$id" ]; then
  if grep -q "Invalid generic resource" "$errors" && [ "$gpus" -gt 0 ]; then
    die "the partition has no GPUs for --gpus-per-task=$gpus: CARDIOBO_GPUS=0 jobs/submit.sh $stage runs on its CPUs"
  elif grep -q "Requested node configuration is not available\|Memory specification can not be satisfied" "$errors"; then
    die "no node of the partition has what jobs/$stage.slurm's #SBATCH lines ask for: ask for less," \
      "e.g. jobs/submit.sh $stage --cpus-per-task=2 --mem=4G"
  fi
  die "sbatch refused jobs/$stage.slurm (its message above)"
fi
gpu_text="no GPU"
case $stage in train | estimate | experiment) [ "$gpus" -eq 0 ] || gpu_text="$gpus GPU(s) per task" ;; esac
echo "jobs/submit.sh: $stage: job $id, array $array, $gpu_text" >&2
echo "$id"
# sbatch --wait ends with the job's status.
[ "$status" -eq 0 ] || die "job $id ended with status $status (sbatch --wait; the log: cardiobo-$stage-${id}_<task>.log)"
