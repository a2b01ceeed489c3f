#!/usr/bin/env bash
# jobs/*.slurm on a real Slurm (ctest label slurm): a private single-node cluster as Debian 12
# ships it (tests/jobs/private_slurm.sh: slurmctld, slurmd 22.05, munge, MpiDefault=none, no GPUs),
# and the chain a new user submits there with jobs/submit.sh on a CPU-only partition
# (CARDIOBO_GPUS=0), each stage held by sbatch dependencies on the ones it needs: geometry (a
# 400-node heart and its 800-node twin) → prepare and train → synth (two cases) → estimate (2 ranks
# through srun) and experiment (2 ranks), at test_jobs.sh's sizes. Checked: every output with
# `cardiobo info`; the arrays one task per item, all completed; one-rank stages run without an srun
# step, estimate's 2 ranks under srun --mpi=pmix and one MPI world of 2 (cardiobo's log); cardiobo
# under srun without PMIx ending in one line; every script taken by a plain sbatch --test-only
# (only CPUs and memory cut to the node's: no GPU request to refuse);
# submit.sh's line for a GPU asked of this partition; and an estimate requeued mid-run (scontrol
# requeue) that resumes from its checkpoint to the uninterrupted run's trace, bit for bit.
# Skips (exit 77) without the packages: CARDIOBO_SLURM=1 tools/setup.sh installs them. About 90 s
# on two cores.
#   tests/jobs/test_slurm.sh build/bin/cardiobo SCRATCH_DIR
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 CARDIOBO SCRATCH_DIR" >&2; exit 2; }
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
mkdir -p "$2"
scratch=$(cd "$2" && pwd)/jobs_on_slurm
start=$SECONDS
source "$root/tests/jobs/private_slurm.sh"

missing=$(slurm_missing)
if [ -n "$missing" ]; then
  echo "test_slurm.sh: skipped: $missing not installed (CARDIOBO_SLURM=1 tools/setup.sh installs Slurm and munge)"
  exit 77
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "test_slurm.sh: skipped: a private Slurm needs root (slurmd starts each job as its submitter)"
  exit 77
fi

# Nothing of a Slurm this runs inside, nor the caller's own settings, may reach the private one.
unset "${!SLURM_@}" "${!SBATCH_@}" "${!SRUN_@}" "${!CARDIOBO_@}" "${!OMPI_MCA_@}"
rm -rf "$scratch"
mkdir -p "$scratch"
# Short, for munge's socket path.
daemons=$(mktemp -d /tmp/cardiobo-slurm.XXXXXX)
cleanup() {
  local status=$?
  if [ -n "${SLURM_CONF:-}" ]; then
    scancel --quiet --full --user=root 2> /dev/null || true
    for _ in $(seq 50); do
      [ -z "$(squeue -h -o %i 2> /dev/null)" ] && break
      sleep 0.2
    done
  fi
  slurm_stop
  rm -rf "$daemons"
  exit "$status"
}
trap cleanup EXIT
trap 'exit 143' INT TERM
slurm_start "$daemons"
echo "test_slurm.sh: private Slurm up in $daemons (slurmctld port $slurmctld_port) after $((SECONDS - start)) s"

fail() {
  echo "test_slurm.sh: $*" >&2
  for log in "$scratch"/*.log; do
    [ -f "$log" ] && { echo "--- $log" >&2; tail -n 15 "$log" >&2; }
  done
  echo "--- slurmctld.log" >&2
  grep -i 'error' "$daemons/log/slurmctld.log" | tail -n 10 >&2 || true
  exit 1
}

# has SCHEMA FILE [TEXT]: FILE is a cardiobo file of that schema whose description holds TEXT.
has() {
  local described
  [ -f "$2" ] || fail "$2: missing"
  described=$("$bin" info "$2" 2>&1) || fail "$2: cardiobo info failed: $described"
  [[ ${described%%$'\n'*} == *": cardiobo.$1 v"* ]] || fail "$2: not a cardiobo.$1 file: ${described%%$'\n'*}"
  [[ $described == *"${3:-}"* ]] || fail "$2: '$3' not in its description"
}

# wait_for JOB[:JOB...]: waits for the jobs to end (sbatch --wait on a job that depends on them),
# false unless they all completed. Bounded, so that the test stops its cluster before ctest's
# timeout would kill it with the daemons still running.
wait_for() {
  local barrier
  barrier=$(timeout 240 sbatch --wait --parsable --dependency=afterok:$1 --kill-on-invalid-dep=yes --output=/dev/null \
    "${small[@]}" --wrap=true) || return 1
  # One cancelled for a dependency that failed ends with status 0 too.
  [ "$(squeue -h -j "${barrier%%;*}" -t all -o %T)" = COMPLETED ]
}

# completed JOB TASKS: every task of array JOB completed, and there are TASKS of them.
completed() {
  local states
  states=$(squeue -h -j "$1" -t all -r -o "%i %T" 2>&1) || fail "job $1: squeue: $states"
  [ "$(grep -c COMPLETED <<< "$states")" -eq "$2" ] || fail "job $1: expected $2 completed task(s): $(tr '\n' ' ' <<< "$states")"
  [ "$(wc -l <<< "$states")" -eq "$2" ] || fail "job $1: more tasks than $2: $(tr '\n' ' ' <<< "$states")"
}

ranks=1
if [[ $("$bin" --version) == *"(MPI)"* ]]; then ranks=2; fi
out=$scratch/out
patient=$out/patient1
cases=$patient/cases
export CARDIOBO_BIN=$bin CARDIOBO_OUT=$out CARDIOBO_PATIENTS=patient1 CARDIOBO_GPUS=0
export CARDIOBO_SET="conductivity.calibrate=false time.duration_ms=60"
export CARDIOBO_INFARCTS="segments=7,8 theta=0.5; segments=5,6,11,12 theta=0.5"
# 41 evaluations (5, then batches of 2) take a second: time to requeue one mid-run.
export CARDIOBO_BATCH=2 CARDIOBO_ESTIMATE_ARGS="--budget 41"
# The node has 2 CPUs and the headers ask for a real node's 4-8 per task; the logs land here.
small=(--cpus-per-task=1 --mem=1G --time=00:10:00)
cd "$scratch"

# A plain sbatch of every script is taken (no GPU asked for, so any partition has what they ask),
# and a GPU asked of this partition is refused, submit.sh saying what to set.
for job in geometry prepare train synth estimate experiment; do
  taken=$(sbatch --test-only "${small[@]}" --ntasks=1 "$root/jobs/$job.slurm" 2>&1) ||
    fail "a plain sbatch of jobs/$job.slurm was refused: $taken"
done
refused=$(CARDIOBO_GPUS=1 bash "$root/jobs/submit.sh" train --test-only "${small[@]}" 2>&1) &&
  fail "a GPU was granted on a partition without any: $refused"
[[ $refused == *"Invalid generic resource"*$'\n'"jobs/submit.sh: the partition has no GPUs for --gpus-per-task=1: CARDIOBO_GPUS=0 jobs/submit.sh train runs on its CPUs" ]] ||
  fail "CARDIOBO_GPUS=1 on a partition without GPUs: expected sbatch's error and one line naming CARDIOBO_GPUS=0, got: $refused"

# cardiobo as one srun task, srun's plug-in the site's none: one line that names the fix.
if [[ $("$bin" --version) == *"srun needs --mpi=pmix"* ]]; then
  refused=$(srun --ntasks=1 "${small[@]}" "$bin" --version 2>&1) && fail "cardiobo started under srun without PMIx: $refused"
  [ "$(grep -c '^cardiobo: ' <<< "$refused")" -eq 1 ] && [[ $refused == *"CARDIOBO_SRUN_ARGS=--mpi=pmix"* ]] &&
    [[ $refused != *"OMPI was not built"* ]] || fail "cardiobo under srun without PMIx: expected one line naming CARDIOBO_SRUN_ARGS=--mpi=pmix, got: $refused"
  started=$(srun --mpi=pmix --ntasks=1 "${small[@]}" "$bin" --version 2>&1) || fail "cardiobo under srun --mpi=pmix: $started"
fi

cat > "$scratch/tiny.yaml" << EOF
name: tiny
simulation: {time: {duration_ms: 60}}
hearts:
  - {name: patient1, heart: $patient/heart.h5, vae: $patient/vae.h5, measure_on: $patient/heart_fine.h5}
cases:
  list:
    - {id: lateral, heart: patient1, segments: [5, 6, 11, 12]}
    - {id: inferior, heart: patient1, segments: [3, 4]}
methods:
  - {name: bo, kind: bo-vae, acquisition: ei-post1, budget: 6}
EOF

# The chain at once, each stage waiting on what it needs (aftercorr: estimate's task k after
# synth's task k), then a last job that waits on both ends, which sbatch --wait waits for.
submit() { bash "$root/jobs/submit.sh" "$@" "${small[@]}"; }
geo=$(CARDIOBO_GEOMETRY_ARGS="--nodes 400 --set torso.subdivisions=3" CARDIOBO_FINE=1 submit geometry)
prep=$(submit prepare --dependency=afterok:$geo)
train=$(CARDIOBO_SAMPLES=300 CARDIOBO_TRAIN_ARGS="--epochs 2 --hidden 16 --seed 3" submit train --dependency=afterok:$geo)
synth=$(submit synth --dependency=afterok:$prep)
est=$(submit estimate --ntasks=$ranks --dependency=aftercorr:$synth,afterok:$train)
exp=$(CARDIOBO_STUDIES=$scratch/tiny.yaml submit experiment --ntasks=$ranks --dependency=afterok:$prep:$train)
wait_for "$est:$exp" || fail "the chain did not finish (a stage failed, its log below)"
echo "test_slurm.sh: the chain ran in $((SECONDS - start)) s"

completed "$geo" 1
completed "$prep" 1
completed "$train" 1
completed "$synth" 2
completed "$est" 2
completed "$exp" 1
has heart "$patient/heart.h5" "/ecg/transfer "
has heart "$patient/heart_fine.h5" "/ecg/transfer "
has dataset "$patient/train.h5"
has vae "$patient/vae.h5" "/priors/"
has codes "$patient/vae_codes.h5"
for k in 0 1; do
  has simulation "$cases/case$k/simulation.h5"
  has ecg "$cases/case$k/measured.h5"
  has estimate "$cases/case$k/estimate.h5" "/trace/values  float64  [41]"
done
has experiment "$out/tiny/results.h5" "/cases/inferior/"
has study-run "$out/tiny/runs/lateral/bo.h5"

grep -q "\[direct, 1 rank(s)\] $bin geometry" "cardiobo-geometry-${geo}_0.log" ||
  fail "geometry did not run cardiobo directly in its allocation (cardiobo-geometry-${geo}_0.log)"
if [ "$ranks" -gt 1 ]; then
  for k in 0 1; do
    log=cardiobo-estimate-${est}_$k.log
    grep -q "\[srun --mpi=pmix, 2 rank(s)\] $bin estimate" "$log" || fail "estimate $k was not started by srun --mpi=pmix on 2 ranks ($log)"
    grep -q "2 rank(s);" "$log" || fail "estimate $k did not run on 2 MPI ranks ($log)"
  done
  grep -q "\[srun --mpi=pmix, 2 rank(s)\] $bin experiment" "cardiobo-experiment-${exp}_0.log" ||
    fail "experiment was not started by srun --mpi=pmix on 2 ranks (cardiobo-experiment-${exp}_0.log)"
fi

# Case 0 again under another name, suspended as soon as its first checkpoint is there (after the
# initial design, 5 of 41 evaluations) and requeued: the second run resumes from the checkpoint, to
# the trace of the uninterrupted run of the chain. sbatch --wait would return at the requeue, so a
# job that depends on it is waited for instead.
requeued=$(CARDIOBO_ESTIMATE_NAME=requeued submit estimate --ntasks=$ranks --array=0)
checkpoint=$cases/case0/requeued.h5.checkpoint.h5
for _ in $(seq 1200); do
  [ -f "$checkpoint" ] && break
  sleep 0.05
done
[ -f "$checkpoint" ] || fail "the estimate to requeue wrote no checkpoint in 60 s"
scontrol suspend "$requeued" 2> /dev/null || true # a run already finished is requeued all the same
scontrol requeue "$requeued" || fail "scontrol requeue $requeued failed"
for _ in $(seq 300); do
  [ "$(squeue -h -j "$requeued" -o %T)" = PENDING ] && break
  sleep 0.1
done
# Slurm holds a job requeued while suspended (JobHeldAdmin), and any requeued job for two minutes
# (its BeginTime); the test does not wait that long.
scontrol release "$requeued" 2> /dev/null || true
scontrol update JobId="$requeued" StartTime=now || fail "job $requeued: its start could not be brought forward"
wait_for "$requeued" || fail "the requeued estimate failed"
log=cardiobo-estimate-${requeued}_0.log
grep -q "requeued (restart 1)" "$log" || fail "the restart was not logged ($log)"
resumed=$(grep -o "resuming from $checkpoint: [0-9]* evaluations" "$log") || fail "the requeued estimate did not resume ($log)"
has estimate "$cases/case0/requeued.h5" "/trace/values  float64  [41]"
/usr/bin/python3 - "$cases/case0/estimate.h5" "$cases/case0/requeued.h5" << 'EOF' || fail "the requeued estimate's trace differs from the uninterrupted run's"
import sys, h5py, numpy
a, b = (h5py.File(p, "r")["trace/values"][()] for p in sys.argv[1:])
sys.exit(0 if numpy.array_equal(a, b) else 1)
EOF
echo "test_slurm.sh: the chain and a requeued estimate (${resumed#resuming from $checkpoint: } of 41 when requeued) ran on a private Slurm in $((SECONDS - start)) s"
