#!/bin/bash
# Stage 6: studies (`cardiobo experiment`: every case × method, BO-VAE against FS and FH, metrics
# and paired tests; docs/study.md), one per array task, into $CARDIOBO_OUT/<study file's stem>/.
# The cases are spread over CARDIOBO_RANKS MPI ranks, a GPU each where jobs/submit.sh asks for
# them (case k on rank k mod R), in a folder every rank must see; rank 0 writes results.h5,
# results.csv and summary.md at the end.
# The shipped studies read out/<patient>/{heart,heart_fine,vae,vae_d5}.h5 relative to their YAML,
# that is jobs/geometry.slurm (CARDIOBO_FINE=1 for mismatch27), prepare.slurm and train.slurm
# (twice for synthetic27 and mismatch27: vae and vae_d5) with the default CARDIOBO_OUT.
#   jobs/submit.sh experiment --dependency=afterok:<prepare job>:<train job>   # task i: study i
#   CARDIOBO_STUDIES=studies/mine.yaml jobs/submit.sh experiment               # a study of your own
#   CARDIOBO_GPUS=0 jobs/submit.sh experiment                                  # a CPU-only partition
#   CARDIOBO_RANKS=2 bash jobs/experiment.slurm       # without SLURM: every study under mpirun -n 2
# Variables (and those of jobs/common.sh; CARDIOBO_SET is not used: a study states its forward model):
#   CARDIOBO_STUDIES          study files, separated by spaces (default: configs/experiments/
#                             synthetic27.yaml, mismatch27.yaml and ablation27.yaml)
#   CARDIOBO_EXPERIMENT_ARGS  more `cardiobo experiment` options, e.g. "--checkpoint-interval 60"
# A requeued job runs the same command again, which is how `experiment` resumes: finished
# case × method runs are skipped, checkpointed ones (every 10 s) replayed, to the uninterrupted
# study's results. Resume on the same kind of device: GPU float32 rounds otherwise than the CPU.
#SBATCH --job-name=cardiobo-experiment
#SBATCH --array=0-2
#SBATCH --ntasks=4
#SBATCH --cpus-per-task=4
#SBATCH --mem=32G
#SBATCH --time=24:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=%x-%A_%a.log
set -euo pipefail
# sbatch runs a copy of this file from its spool folder: common.sh is looked for in CARDIOBO_ROOT,
# beside this file, then in the folder sbatch was called from.
for jobs in ${CARDIOBO_ROOT:+"$CARDIOBO_ROOT/jobs"} "$(dirname "$0")" "${SLURM_SUBMIT_DIR:-.}/jobs"; do
  [ -f "$jobs/common.sh" ] && break
done
[ -f "$jobs/common.sh" ] || { echo "$0: jobs/common.sh: not found; set CARDIOBO_ROOT to the repository" >&2; exit 1; }
source "$jobs/common.sh" experiment

read -ra experiment_args <<< "${CARDIOBO_EXPERIMENT_ARGS:-}"
array_indices ${#studies[@]} CARDIOBO_STUDIES
for i in "${indices[@]}"; do
  study=${studies[$i]}
  [ -f "$study" ] || die "CARDIOBO_STUDIES: $study: no such study file"
  folder=$out/$(basename "${study%.*}")
  launch "$ranks" "$bin" experiment "$study" -o "$folder" --device "$device" \
    ${experiment_args[@]+"${experiment_args[@]}"}
done
