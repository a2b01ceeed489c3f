#!/usr/bin/env bash
# cardiobo started as srun starts a task under its MPI plug-in none (Slurm's MpiDefault as
# shipped), srun's variables set by hand: where its Open MPI would abort in MPI_Init (20 lines,
# Debian's 4.1), one line naming srun --mpi=pmix and CARDIOBO_SRUN_ARGS, exit 1; the task of
# rank 1 says nothing; the batch script's own step (no SLURM_STEP_ID) starts. Skips (77) where the
# MPI starts without PMIx (cardiobo --version says).
#   tests/mpi/test_srun_without_pmix.sh build/bin/cardiobo
set -euo pipefail
bin=$1
fail() {
  echo "test_srun_without_pmix.sh: $*" >&2
  exit 1
}
version=$("$bin" --version)
if [[ $version != *"srun needs --mpi=pmix"* ]]; then
  echo "test_srun_without_pmix.sh: skipped: $version starts under srun without PMIx"
  exit 77
fi
unset "${!SLURM_@}" "${!PMIX_@}" "${!PMI_@}"
task=(SLURM_JOB_ID=7 SLURM_STEP_ID=1 SLURM_STEPID=1 SLURM_NTASKS=1 SLURM_NODELIST=localhost)

status=0
said=$(env "${task[@]}" SLURM_PROCID=0 "$bin" --version 2>&1) || status=$?
[ "$status" -eq 1 ] || fail "an srun task without PMIx: exit status $status, not 1: $said"
expected="cardiobo: error: started by srun without its PMIx plug-in (srun --mpi=none or pmi2, as the site's MpiDefault may be), which this Open MPI needs to start; run srun --mpi=pmix (jobs/*.slurm: CARDIOBO_SRUN_ARGS=--mpi=pmix; srun --mpi=list names the plug-ins)"
[ "$said" = "$expected" ] || fail "an srun task without PMIx: expected one line naming --mpi=pmix, got: $said"

status=0
said=$(env "${task[@]}" SLURM_NTASKS=2 SLURM_PROCID=1 "$bin" --version 2>&1) || status=$?
[ "$status" -eq 1 ] && [ -z "$said" ] || fail "rank 1 of such a step: expected exit 1 and silence, got $status: $said"

said=$(env SLURM_JOB_ID=7 SLURM_PROCID=0 SLURM_NTASKS=1 OMPI_MCA_ess_singleton_isolated=1 "$bin" --version 2>&1) ||
  fail "the batch script's own step (no SLURM_STEP_ID) did not start: $said"
[ "$said" = "$version" ] || fail "the batch script's own step: $said"
echo "test_srun_without_pmix.sh: one line under srun without PMIx; the batch step starts"
