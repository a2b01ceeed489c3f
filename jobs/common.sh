# Sourced by every jobs/*.slurm (`source common.sh NAME`): the settings the jobs share, one
# launcher that works inside a SLURM job and without SLURM, and the checks that make each stage
# safe to run again (a requeued job starts from the top). jobs/README.md describes the jobs.
#
# Variables, all optional:
#   CARDIOBO_BIN        the cardiobo executable (default: <repository>/build/bin/cardiobo)
#   CARDIOBO_OUT        the output tree, <CARDIOBO_OUT>/<patient>/... (default: <repository>/out)
#   CARDIOBO_DEVICE     --device of every command that takes one: auto, cpu or cuda (default: auto)
#   CARDIOBO_RANKS      MPI ranks of the jobs that use MPI, estimate and experiment
#                       (default: SLURM_NTASKS, else 1)
#   CARDIOBO_SET        forward-model overrides for prepare, simulate, synth and estimate, separated
#                       by spaces: "time.duration_ms=150 conductivity.calibrate=false"; synth and
#                       estimate must be given the same ones (the measurement's sampling must match)
#   CARDIOBO_LAUNCHER   auto (default: srun inside a SLURM job, else mpirun for more than one rank,
#                       else the command itself), srun, mpirun or direct
#   CARDIOBO_MPIRUN     the MPI launcher outside SLURM (default: mpirun; e.g. "mpirun --oversubscribe")
#   CARDIOBO_SRUN_ARGS  more srun options, e.g. "--mpi=pmix" where Open MPI needs it told
# Word lists (CARDIOBO_SET, the *_ARGS variables) are split at spaces; a word cannot hold one.
# Empty arrays are expanded as ${a[@]+"${a[@]}"}: bash before 4.4 (still on some clusters) calls
# "${a[@]}" of an empty array unbound under set -u.

job=${1:?common.sh: source it with the job name}

die() {
  echo "jobs/$job.slurm: $*" >&2
  exit 1
}

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bin=${CARDIOBO_BIN:-$root/build/bin/cardiobo}
out=${CARDIOBO_OUT:-$root/out}
device=${CARDIOBO_DEVICE:-auto}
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
if [ "$launcher" = auto ]; then
  if [ -n "${SLURM_JOB_ID:-}" ] && command -v srun > /dev/null; then launcher=srun; else launcher=mpirun; fi
fi
case $launcher in srun | mpirun | direct) ;; *) die "CARDIOBO_LAUNCHER=$launcher: expected auto, srun, mpirun or direct" ;; esac
# The allocation, not the login shell the job was submitted from, decides the thread count.
if [ -n "${SLURM_CPUS_PER_TASK:-}" ]; then export OMP_NUM_THREADS=$SLURM_CPUS_PER_TASK; fi
if [ "${SLURM_RESTART_COUNT:-0}" -gt 0 ]; then
  echo "jobs/$job.slurm: requeued (restart $SLURM_RESTART_COUNT): finished outputs are kept, checkpoints resumed"
fi

# launch N COMMAND...: COMMAND as N MPI ranks. Since Slurm 22.05 srun no longer takes
# --cpus-per-task from the job, so it is passed on, and the GPUs per task with it; one rank that
# fails stops the others rather than leaving them waiting for it.
launch() {
  local n=$1
  shift
  local how=$launcher
  if [ "$how" = mpirun ] && [ "$n" -eq 1 ]; then how=direct; fi
  echo "jobs/$job.slurm: [$how, $n rank(s)] $*"
  if [ "$n" -gt 1 ] && [ -z "${bin_version:-}" ]; then
    bin_version=$("$bin" --version)
    [[ $bin_version == *"(MPI)"* ]] || die "CARDIOBO_RANKS=$n: $bin was built without MPI (every rank would run the whole command)"
  fi
  case $how in
    srun)
      srun --ntasks="$n" --kill-on-bad-exit=1 ${SLURM_CPUS_PER_TASK:+--cpus-per-task="$SLURM_CPUS_PER_TASK"} \
        ${SLURM_GPUS_PER_TASK:+--gpus-per-task="$SLURM_GPUS_PER_TASK"} ${srun_args[@]+"${srun_args[@]}"} "$@"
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
