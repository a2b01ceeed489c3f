# Sourced by tests/jobs/test_slurm.sh: a private single-node Slurm, the site a new user finds on a
# stock Debian 12 (slurmctld, slurmd 22.05 and munge as packaged, MpiDefault=none, no GPUs), but
# with its own configuration, state, spool, munge key and socket and ports, so that it runs beside
# a system Slurm (or none) and leaves nothing behind.
#   slurm_missing                  prints what is not installed (nothing: all there)
#   slurm_start DIR                starts munged, slurmctld and slurmd with their files in DIR and
#                                  exports SLURM_CONF; returns once the node takes jobs
#   slurm_stop                     stops the daemons slurm_start started (by their pid files)
# The daemons run as root (SlurmUser=root), which a private cluster needs: slurmd starts the jobs
# as their submitter. DIR must be short: munge's socket path has to fit a sockaddr_un (108 bytes).

slurm_missing() {
  local tool missing=()
  for tool in munged mungekey slurmctld slurmd sbatch srun scontrol sinfo; do
    command -v "$tool" > /dev/null || PATH=$PATH:/usr/sbin command -v "$tool" > /dev/null || missing+=("$tool")
  done
  echo "${missing[*]}"
}

# free_ports N: N TCP ports nobody listens on now (the kernel's pick, so two runs side by side
# differ); a race with another program taking one before slurmctld binds it is not worth closing.
free_ports() {
  /usr/bin/python3 - "$1" << 'EOF'
import socket, sys
held = []
for _ in range(int(sys.argv[1])):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    held.append(s)
print(" ".join(str(s.getsockname()[1]) for s in held))
EOF
}

slurm_start() {
  slurm_dir=$1
  local node ports memory_mb
  PATH=$PATH:/usr/sbin
  node=$(hostname -s)
  read -r slurmctld_port slurmd_port < <(free_ports 2)
  # Below the machine's memory: slurmd drains a node whose RealMemory exceeds what it finds.
  memory_mb=$(awk '/^MemTotal:/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
  mkdir -p "$slurm_dir"/{state,spool,log,munge}
  chmod 700 "$slurm_dir/munge"
  mungekey --create --keyfile="$slurm_dir/munge/munge.key" 2> /dev/null ||
    { dd if=/dev/urandom of="$slurm_dir/munge/munge.key" bs=1024 count=1 status=none && chmod 600 "$slurm_dir/munge/munge.key"; }
  munged --socket="$slurm_dir/munge/socket" --key-file="$slurm_dir/munge/munge.key" \
    --pid-file="$slurm_dir/munge/munged.pid" --log-file="$slurm_dir/log/munged.log" \
    --seed-file="$slurm_dir/munge/seed" --force ||
    { echo "private_slurm.sh: munged did not start: $(tail -n 1 "$slurm_dir/log/munged.log" 2> /dev/null)" >&2; return 1; }

  # A plug-in stack of none: /etc/slurm/plugstack.conf belongs to the system's Slurm.
  : > "$slurm_dir/plugstack.conf"
  cat > "$slurm_dir/slurm.conf" << EOF
ClusterName=cardiobotest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$slurmctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$slurm_dir/munge/socket
StateSaveLocation=$slurm_dir/state
SlurmdSpoolDir=$slurm_dir/spool/%n
SlurmctldPidFile=$slurm_dir/slurmctld.pid
SlurmdPidFile=$slurm_dir/slurmd.pid
SlurmctldLogFile=$slurm_dir/log/slurmctld.log
SlurmdLogFile=$slurm_dir/log/slurmd.log
PlugStackConfig=$slurm_dir/plugstack.conf
# As Debian ships it, less what needs systemd's cgroups: no cgroup process tracking or binding.
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MailProg=/bin/true
ReturnToService=2
# A test's chain is short jobs back to back: no grace periods measured in minutes.
KillWait=5
MinJobAge=600
SlurmdTimeout=60
InactiveLimit=0
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$memory_mb State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF=$slurm_dir/slurm.conf
  slurmctld -f "$SLURM_CONF" ||
    { echo "private_slurm.sh: slurmctld did not start: $(tail -n 1 "$slurm_dir/log/slurmctld.log")" >&2; return 1; }
  slurmd -f "$SLURM_CONF" ||
    { echo "private_slurm.sh: slurmd did not start: $(tail -n 1 "$slurm_dir/log/slurmd.log")" >&2; return 1; }
  local state
  for _ in $(seq 60); do
    state=$(sinfo -h -n "$node" -o %T 2> /dev/null || true)
    [ "$state" = idle ] && return 0
    sleep 0.5
  done
  echo "private_slurm.sh: node $node is '$state', not idle, after 30 s: $(tail -n 1 "$slurm_dir/log/slurmd.log")" >&2
  return 1
}

# stop_daemon PIDFILE: ends the daemon the file names and waits for it, so that nothing is left.
stop_daemon() {
  local pid
  [ -f "$1" ] && pid=$(cat "$1") && [ -n "$pid" ] || return 0
  kill "$pid" 2> /dev/null || return 0
  for _ in $(seq 50); do
    kill -0 "$pid" 2> /dev/null || return 0
    sleep 0.2
  done
  kill -9 "$pid" 2> /dev/null || true
}

slurm_stop() {
  [ -n "${slurm_dir:-}" ] || return 0
  # slurmd first, so that it ends its jobs' steps while slurmctld still hears of it.
  stop_daemon "$slurm_dir/slurmd.pid"
  stop_daemon "$slurm_dir/slurmctld.pid"
  stop_daemon "$slurm_dir/munge/munged.pid"
}
