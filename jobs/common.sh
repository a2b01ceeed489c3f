# Sourced by every jobs/*.slurm (`source common.sh NAME`): the settings the jobs share, one
# launcher that works inside a SLURM job and without SLURM, and the checks that make each stage
# safe to run again (a requeued job starts from the top). jobs/README.md describes the jobs.
#
# Variables, all optional:
#   CARDIOBO_BIN        the cardiobo executable (default: <repository>/build/bin/cardiobo)
#   CARDIOBO_OUT        the output tree, <CARDIOBO_OUT>/<patient>/... (default: <repository>/out)
#   CARDIOBO_DEVICE     --device of every command that takes one: auto, cpu or cuda (default: auto;
#                       cpu where CARDIOBO_GPUS=0)
#   CARDIOBO_GPUS       GPUs per task that jobs/submit.sh asks for train, estimate and experiment
#                       (default: 1); 0: none, and the commands run with --device cpu
#   CARDIOBO_RANKS      MPI ranks of the jobs that use MPI, estimate and experiment
#                       (default: SLURM_NTASKS, else 1)
#   CARDIOBO_SET        forward-model overrides for prepare, simulate, synth and estimate, separated
#                       by spaces: "time.duration_ms=150 conductivity.calibrate=false"; synth and
#                       estimate must be given the same ones (the measurement's sampling must match)
#   CARDIOBO_LAUNCHER   auto (default: one rank runs as the command itself; more run under srun
#                       inside a SLURM job, else under mpirun), srun, mpirun or direct
#   CARDIOBO_MPIRUN     the MPI launcher outside SLURM (default: mpirun; e.g. "mpirun --oversubscribe")
#   CARDIOBO_SRUN_ARGS  more srun options, e.g. "--mpi=pmi2"; without an --mpi among them srun is
#                       given --mpi=pmix where cardiobo's Open MPI needs it (and srun has it)
# Word lists (CARDIOBO_SET, the *_ARGS variables) are split at spaces; a word cannot hold one.
# Empty arrays are expanded as ${a[@]+"${a[@]}"}: bash before 4.4 (still on some clusters) calls
# "${a[@]}" of an empty array unbound under set -u.

job=${1:?common.sh: source it with the job name}
# jobs/submit.sh sources this too, to count a stage's items as the job will; its errors are its own.
script=${script:-jobs/$job.slurm}

die() {
  echo "$script: $*" >&2
  exit 1
}

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bin=${CARDIOBO_BIN:-$root/build/bin/cardiobo}
out=${CARDIOBO_OUT:-$root/out}
gpus=${CARDIOBO_GPUS:-}
[[ -z $gpus || $gpus =~ ^[0-9]+$ ]] || die "CARDIOBO_GPUS=$gpus: expected a non-negative integer"
# No GPU asked for: the CPU, unless CARDIOBO_DEVICE names a device (GPUs that the site hands out
# otherwise, --gres=gpu:4).
device=${CARDIOBO_DEVICE:-auto}
if [ "$gpus" = 0 ] && [ -z "${CARDIOBO_DEVICE:-}" ]; then device=cpu; fi
ranks=${CARDIOBO_RANKS:-${SLURM_NTASKS:-1}}
read -ra set_words <<< "${CARDIOBO_SET:-}"
forward=()
for word in ${set_words[@]+"${set_words[@]}"}; do forward+=(--set "$word"); done
read -ra mpirun <<< "${CARDIOBO_MPIRUN:-mpirun}"
read -ra srun_args <<< "${CARDIOBO_SRUN_ARGS:-}"

[ -x "$bin" ] || die "CARDIOBO_BIN=$bin: not an executable (build cardiobo or point CARDIOBO_BIN at it)"
[[ $ranks =~ ^[1-9][0-9]*$ ]] || die "CARDIOBO_RANKS=$ranks: expected a positive integer"
case $device in auto | cpu | cuda) ;; *) die "CARDIOBO_DEVICE=$device: expected auto, cpu or cuda" ;; esac
launcher=${CARDIOBO_LAUNCHER:-auto}
case $launcher in auto | srun | mpirun | direct) ;; *) die "CARDIOBO_LAUNCHER=$launcher: expected auto, srun, mpirun or direct" ;; esac
if [ -z "${submitting:-}" ]; then
  # The allocation, not the login shell the job was submitted from, decides the thread count.
  if [ -n "${SLURM_CPUS_PER_TASK:-}" ]; then export OMP_NUM_THREADS=$SLURM_CPUS_PER_TASK; fi
  if [ "${SLURM_RESTART_COUNT:-0}" -gt 0 ]; then
    echo "$script: requeued (restart $SLURM_RESTART_COUNT): finished outputs are kept, checkpoints resumed"
  fi
  # A job submitted with plain sbatch has no GPU (the headers ask for none, so that they submit to
  # any partition); say so where a GPU would be taken if there were one.
  case $job in train | estimate | experiment)
    if [ -n "${SLURM_JOB_ID:-}" ] && [ -z "$gpus" ] && [ "$device" = auto ] && [ "${SLURM_GPUS_PER_TASK:-0}" = 0 ] &&
      [ -z "${SLURM_JOB_GPUS:-}${CUDA_VISIBLE_DEVICES:-}" ]; then
      echo "$script: this job was given no GPU (jobs/submit.sh asks for CARDIOBO_GPUS, default 1, per task;" \
        "CARDIOBO_GPUS=0 says none is wanted): --device auto runs on the CPU unless the node shows one"
    fi
    ;;
  esac
fi

# The common parts of the shipped lists, which jobs/submit.sh counts to size an array.
read -ra patients <<< "${CARDIOBO_PATIENTS:-patient1 patient2 patient3}"
patient=${CARDIOBO_PATIENT:-patient1}
cases=${CARDIOBO_CASES:-$out/$patient/cases}
IFS=';' read -ra infarcts <<< "${CARDIOBO_INFARCTS:-segments=7,8 theta=0.5;segments=3,4,9,10 theta=0.5;segments=5,6,11,12 theta=0.5}"
shipped=$root/configs/experiments
read -ra studies <<< "${CARDIOBO_STUDIES:-$shipped/synthetic27.yaml $shipped/mismatch27.yaml $shipped/ablation27.yaml}"

# version: cardiobo --version, once.
version() {
  [ -n "${bin_version:-}" ] || bin_version=$("$bin" --version)
}

# pick_srun_mpi: sets `srun_mpi` to the --mpi option srun needs to start this cardiobo, once.
# Debian's Open MPI starts under srun only through its PMIx plug-in, and Slurm as shipped
# (MpiDefault=none) does not use it unless told; cardiobo --version says whether its MPI is such.
# An --mpi of CARDIOBO_SRUN_ARGS, or srun's own SLURM_MPI_TYPE, is the user's choice and stands.
pick_srun_mpi() {
  srun_mpi=() srun_mpi_picked=1
  local word
  for word in ${srun_args[@]+"${srun_args[@]}"}; do [[ $word != --mpi* ]] || return 0; done
  [ -z "${SLURM_MPI_TYPE:-}" ] || return 0
  version
  [[ $bin_version == *"srun needs --mpi=pmix"* ]] || return 0
  local plugins
  plugins=$(srun --mpi=list 2>&1 | awk '/^[ \t]+[a-z0-9_]+$/ {printf "%s%s", sep, $1; sep = " "}') || true
  [[ " $plugins " == *" pmix "* ]] ||
    die "srun offers no PMIx plug-in (srun --mpi=list: ${plugins:-none listed}), which $bin's Open MPI needs to start;" \
      "set CARDIOBO_LAUNCHER=mpirun (Open MPI's mpirun reads the allocation), or CARDIOBO_SRUN_ARGS=--mpi=<plug-in> if another starts it"
  srun_mpi=(--mpi=pmix)
}

# launch N COMMAND...: COMMAND as N MPI ranks. One rank runs as the command itself, in a job in the
# batch script's own step, where Open MPI starts alone whatever srun's MPI plug-in. Since Slurm
# 22.05 srun no longer takes --cpus-per-task from the job, so it is passed on, and the GPUs per
# task with it; one rank that fails stops the others rather than leaving them waiting for it.
launch() {
  local n=$1
  shift
  local how=$launcher
  if [ "$how" = auto ]; then
    if [ "$n" -eq 1 ]; then
      how=direct
    elif [ -n "${SLURM_JOB_ID:-}" ] && command -v srun > /dev/null; then
      how=srun
    else
      how=mpirun
    fi
  fi
  if [ "$how" = mpirun ] && [ "$n" -eq 1 ]; then how=direct; fi
  if [ "$n" -gt 1 ]; then
    version
    [[ $bin_version == *"(MPI)"* ]] || die "CARDIOBO_RANKS=$n: $bin was built without MPI (every rank would run the whole command)"
  fi
  local gpu_option=()
  if [ "$how" = srun ]; then
    [ -n "${srun_mpi_picked:-}" ] || pick_srun_mpi
    if [ "${SLURM_GPUS_PER_TASK:-0}" != 0 ]; then gpu_option=(--gpus-per-task="$SLURM_GPUS_PER_TASK"); fi
  fi
  local shown=$how
  if [ "$how" = srun ]; then shown="srun${srun_mpi[0]:+ ${srun_mpi[0]}}"; fi
  echo "$script: [$shown, $n rank(s)] $*"
  case $how in
    srun)
      srun --ntasks="$n" --kill-on-bad-exit=1 ${SLURM_CPUS_PER_TASK:+--cpus-per-task="$SLURM_CPUS_PER_TASK"} \
        ${gpu_option[@]+"${gpu_option[@]}"} ${srun_mpi[@]+"${srun_mpi[@]}"} ${srun_args[@]+"${srun_args[@]}"} "$@"
      ;;
    mpirun)
      command -v "${mpirun[0]}" > /dev/null || die "CARDIOBO_MPIRUN=${mpirun[0]}: not found (CARDIOBO_RANKS=$n needs it)"
      "${mpirun[@]}" -n "$n" "$@"
      ;;
    direct)
      [ "$n" -eq 1 ] || die "CARDIOBO_LAUNCHER=direct: cannot start CARDIOBO_RANKS=$n ranks"
      "$@"
      ;;
  esac
}

# array_indices N WHAT: sets `indices` to the items of N this job works on: the one at
# SLURM_ARRAY_TASK_ID in an array job (0-based), else all of them in turn.
array_indices() {
  local n=$1 what=$2
  [ "$n" -gt 0 ] || die "$what: empty"
  if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
    [ "$SLURM_ARRAY_TASK_ID" -lt "$n" ] ||
      die "SLURM_ARRAY_TASK_ID=$SLURM_ARRAY_TASK_ID: $what has $n item(s); submit with --array=0-$((n - 1))"
    indices=("$SLURM_ARRAY_TASK_ID")
  else
    mapfile -t indices < <(seq 0 $((n - 1)))
  fi
}

# is_cardiobo SCHEMA FILE: FILE is a readable cardiobo file of that schema. Outputs appear by a
# rename once complete, so one that reads is finished; a stage that finds it skips its work.
is_cardiobo() {
  local described
  [ -f "$2" ] && described=$("$bin" info "$2" 2> /dev/null) || return 1
  [[ ${described%%$'\n'*} == *": cardiobo.$1 v"* ]]
}

# is_prepared FILE: a heart file that `cardiobo prepare` has given its operators and ECG transfer.
is_prepared() {
  local described
  [ -f "$1" ] && described=$("$bin" info "$1" 2> /dev/null) || return 1
  [[ $described == *"/ecg/transfer "* ]]
}

# require SCHEMA FILE JOB [VARIABLE]: stops unless FILE (the value of VARIABLE, where one names
# it) is such a file, naming the job that makes it.
require() {
  is_cardiobo "$1" "$2" || die "${4:+$4=}$2: missing or not a cardiobo.$1 file (jobs/$3.slurm makes it)"
}
