#!/usr/bin/env bash
# jobs/*.slurm without SLURM, end to end at CI size (ctest jobs.run_without_slurm): geometry (a
# 400-node heart and its 800-node twin), prepare, a tiny VAE, two synthetic cases (an infarct
# spec and a θ file), their estimates under mpirun -n 2 where MPI is built (array task 1 alone,
# then every case: case 0 afresh, case 1 resumed from its checkpoint and extended), a two-case
# study measured on the fine heart, one estimate again as a requeued SLURM array task with a
# stand-in for srun, and a missing input refused. Every output is checked with `cardiobo info`.
# About 20 s on two cores.
#   tests/jobs/test_jobs.sh build/bin/cardiobo SCRATCH_DIR
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 CARDIOBO SCRATCH_DIR" >&2; exit 2; }
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
scratch=$2/jobs_without_slurm
rm -rf "$scratch"
mkdir -p "$scratch"
start=$SECONDS

# Without SLURM means without any of it: a ctest run inside an allocation must not reach srun, nor
# the caller's own CARDIOBO_* settings the jobs.
unset "${!SLURM_@}" "${!CARDIOBO_@}"
export CARDIOBO_BIN=$bin CARDIOBO_OUT=$scratch/out CARDIOBO_PATIENTS=patient1 CARDIOBO_DEVICE=cpu
export CARDIOBO_SET="conductivity.calibrate=false time.duration_ms=60"
# A cardiobo started without mpirun is an Open MPI singleton, which forks a daemon it never uses
# (0.2 s of each command's 0.5 s start here).
export OMPI_MCA_ess_singleton_isolated=1
ranks=1
if [[ $("$bin" --version) == *"(MPI)"* ]] && command -v mpirun > /dev/null; then ranks=2; fi
patient=$CARDIOBO_OUT/patient1
cases=$patient/cases

fail() {
  echo "test_jobs.sh: $*" >&2
  exit 1
}

# stage LOG JOB [VARIABLE=VALUE...]: jobs/JOB.slurm with those variables, its output in LOG.log.
stage() {
  local log=$scratch/$1.log job=$2
  shift 2
  echo "test_jobs.sh: $job $*"
  env "$@" bash "$root/jobs/$job.slurm" > "$log" 2>&1 || { tail -n 20 "$log" >&2; fail "jobs/$job.slurm failed (log: $log)"; }
}

# has SCHEMA FILE [TEXT]: FILE is a cardiobo file of that schema whose description holds TEXT.
has() {
  local described
  [ -f "$2" ] || fail "$2: missing"
  described=$("$bin" info "$2" 2>&1) || fail "$2: cardiobo info failed: $described"
  [[ ${described%%$'\n'*} == *": cardiobo.$1 v"* ]] || fail "$2: not a cardiobo.$1 file: ${described%%$'\n'*}"
  [[ $described == *"${3:-}"* ]] || fail "$2: '$3' not in its description"
}

# A torso of 642 rather than 2 562 vertices: the BEM factorisation is most of prepare's time.
stage geometry geometry CARDIOBO_GEOMETRY_ARGS="--nodes 400 --set torso.subdivisions=3" CARDIOBO_FINE=1
has heart "$patient/heart.h5"
has heart "$patient/heart_fine.h5"
[[ $("$bin" info "$patient/heart_fine.h5" --config) == *$'\n'"  nodes: 800"$'\n'* ]] ||
  fail "$patient/heart_fine.h5: its config's heart.nodes is not 2 × 400"

stage prepare prepare
has heart "$patient/heart.h5" "/ecg/transfer "
has heart "$patient/heart_fine.h5" "/ecg/transfer "

stage train train CARDIOBO_SAMPLES=300 CARDIOBO_TRAIN_ARGS="--epochs 2 --hidden 16 --seed 3"
has dataset "$patient/train.h5"
has vae "$patient/vae.h5" "/priors/"
has codes "$patient/vae_codes.h5"

"$bin" decode -q "$patient/heart.h5" "$patient/vae.h5" --z 0,0 -o "$scratch/theta.h5" || fail "cardiobo decode failed"
stage synth synth CARDIOBO_INFARCTS="segments=7,8 theta=0.5; $scratch/theta.h5"
for k in 0 1; do
  has simulation "$cases/case$k/simulation.h5"
  has ecg "$cases/case$k/measured.h5"
done

# Budgets on batch boundaries (5 initial points, then batches of 2): 7 extended to 9 is the
# uninterrupted 9, as a requeued run continues.
stage estimate-task1 estimate SLURM_ARRAY_TASK_ID=1 CARDIOBO_RANKS=$ranks CARDIOBO_BATCH=2 CARDIOBO_ESTIMATE_ARGS="--budget 7"
has estimate "$cases/case1/estimate.h5" "/trace/values  float64  [7]"
[ ! -e "$cases/case0/estimate.h5" ] || fail "array task 1 also estimated case 0"
stage estimate-all estimate CARDIOBO_RANKS=$ranks CARDIOBO_BATCH=2 CARDIOBO_ESTIMATE_ARGS="--budget 9"
has estimate "$cases/case0/estimate.h5" "/trace/values  float64  [9]"
has estimate "$cases/case1/estimate.h5" "/trace/values  float64  [9]"
grep -q "resuming from $cases/case1/estimate.h5.checkpoint.h5: 7 evaluations" "$scratch/estimate-all.log" ||
  fail "case 1 was not resumed from its checkpoint (log: $scratch/estimate-all.log)"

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
stage experiment experiment CARDIOBO_STUDIES="$scratch/tiny.yaml" CARDIOBO_RANKS=$ranks
has experiment "$CARDIOBO_OUT/tiny/results.h5" "/cases/inferior/"
has study-run "$CARDIOBO_OUT/tiny/runs/lateral/bo.h5"

# The same job as a requeued SLURM array task, srun replaced by a stand-in that records its options
# and starts the ranks: the ranks come from SLURM_NTASKS, the threads from SLURM_CPUS_PER_TASK
# (not the caller's OMP_NUM_THREADS), srun is told --mpi=pmix where cardiobo's Open MPI needs it
# (the stand-in offers it), a single rank runs without srun, and case 0 resumes from its finished
# checkpoint.
mkdir -p "$scratch/fake"
cat > "$scratch/fake/srun" << 'EOF'
#!/usr/bin/env bash
set -euo pipefail
if [ "$*" = --mpi=list ]; then
  printf 'MPI plugin types are...\n\tpmix\n\tnone\n\tpmi2\nspecific pmix plugin versions available: pmix_v4\n'
  exit 0
fi
n=1
options=()
while [[ $1 == --* ]]; do
  options+=("$1")
  if [[ $1 == --ntasks=* ]]; then n=${1#--ntasks=}; fi
  shift
done
echo "${options[*]}" >> "$(dirname "$0")/srun.log"
# mpirun would take these variables for a real allocation and start its daemons with srun.
unset "${!SLURM_@}"
if [ "$n" -gt 1 ]; then exec mpirun -n "$n" "$@"; else exec "$@"; fi
EOF
chmod +x "$scratch/fake/srun"
stage estimate-slurm estimate PATH="$scratch/fake:$PATH" SLURM_JOB_ID=1 SLURM_ARRAY_TASK_ID=0 SLURM_NTASKS=$ranks \
  SLURM_CPUS_PER_TASK=1 SLURM_GPUS_PER_TASK=1 SLURM_RESTART_COUNT=1 OMP_NUM_THREADS=2 CARDIOBO_BATCH=2 \
  CARDIOBO_ESTIMATE_ARGS="--budget 9"
if [ "$ranks" -gt 1 ]; then
  expected="--ntasks=$ranks --kill-on-bad-exit=1 --cpus-per-task=1 --gpus-per-task=1"
  if [[ $("$bin" --version) == *"srun needs --mpi=pmix"* ]]; then expected+=" --mpi=pmix"; fi
  [ "$(cat "$scratch/fake/srun.log")" = "$expected" ] || fail "srun was given: $(cat "$scratch/fake/srun.log")"
else
  [ ! -e "$scratch/fake/srun.log" ] || fail "one rank was started through srun: $(cat "$scratch/fake/srun.log")"
fi
grep -q "requeued (restart 1)" "$scratch/estimate-slurm.log" || fail "the restart was not logged ($scratch/estimate-slurm.log)"
grep -q "device: cpu (1 OpenMP threads)" "$scratch/estimate-slurm.log" ||
  fail "OMP_NUM_THREADS is not SLURM_CPUS_PER_TASK ($scratch/estimate-slurm.log)"
grep -q -- "-o $cases/case0/estimate.h5 --batch 2 --resume" "$scratch/estimate-slurm.log" ||
  fail "case 0 was not resumed ($scratch/estimate-slurm.log)"
has estimate "$cases/case0/estimate.h5" "/trace/values  float64  [9]"

refused=$(CARDIOBO_VAE=$scratch/none.h5 bash "$root/jobs/estimate.slurm" 2>&1) && fail "a missing VAE was not refused"
[ "$refused" = "jobs/estimate.slurm: CARDIOBO_VAE=$scratch/none.h5: missing or not a cardiobo.vae file (jobs/train.slurm makes it)" ] ||
  fail "a missing VAE: expected one line naming CARDIOBO_VAE, got: $refused"

echo "test_jobs.sh: every job ran without SLURM ($ranks MPI rank(s) for estimate and experiment) in $((SECONDS - start)) s"
