#!/usr/bin/env bash
# Generation on a real Slurm cluster: a one-node cluster on localhost (munged, slurmctld and
# slurmd with a key, a config, state and spool folders of this test's own; no cgroups), a job
# array of three tasks running docs/cluster/slurm_generate.sh at test size, then `finalize`.
# The dataset must be byte-identical to a single-process run. The daemons are stopped at the end
# whatever happens.
#
#   tests/cluster/slurm_test.sh CAD2SKILL_BINARY SOURCE_DIR
#
# Exit 0: passed; 1: failed; 77: skipped (not root: slurmd must run jobs as their user).
set -euo pipefail
bin=$(realpath "$1")
src=$(realpath "$2")

if [ "$(id -u)" -ne 0 ]; then
  echo "slurm_test: skipped: slurmd needs root (make test runs as root)"
  exit 77
fi
for tool in munged slurmctld slurmd sbatch sinfo scontrol; do
  command -v "$tool" > /dev/null || {
    echo "slurm_test: $tool not found (scripts/install-deps.sh installs slurm-wlm and munge)" >&2
    exit 1
  }
done

work=$(mktemp -d /tmp/cad2skill_slurm.XXXXXX)
chmod 755 "$work"
pids=()
stop() {
  local rc=$?
  for pid in "${pids[@]}"; do kill "$pid" 2> /dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2> /dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2> /dev/null || true
  done
  if [ "$rc" -ne 0 ]; then
    for log in "$work"/*.log "$work"/logs/*; do
      [ -f "$log" ] && { echo "--- $log"; tail -20 "$log"; }
    done
  fi
  rm -rf "$work"
  exit "$rc"
}
trap stop EXIT
trap 'exit 1' INT TERM

# munge: a key of our own and a socket in our folder.
mkdir -p "$work/munge"
chmod 700 "$work/munge"
head -c 1024 /dev/urandom > "$work/munge/munge.key"
chmod 400 "$work/munge/munge.key"
socket=$work/munge/munge.socket
munged --foreground --force --key-file="$work/munge/munge.key" --socket="$socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munged.log" \
  --seed-file="$work/munge/munged.seed" 2> "$work/munged.stderr.log" &
pids+=($!)
for _ in $(seq 100); do [ -S "$socket" ] && break; sleep 0.1; done
[ -S "$socket" ] || { echo "slurm_test: munged did not start" >&2; exit 1; }

# Ports from the process id, so that two checkouts testing at once do not collide.
port=$((20000 + $$ % 20000 * 2))
mkdir -p "$work/state" "$work/spool" "$work/logs"
cat > "$work/slurm.conf" << EOF
ClusterName=cad2skilltest
SlurmctldHost=localhost
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=localhost CPUs=$(nproc) RealMemory=1024 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$work/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" 2> "$work/slurmctld.stderr.log" &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" 2> "$work/slurmd.stderr.log" &
pids+=($!)
for _ in $(seq 300); do
  state=$(sinfo -h -n localhost -o %t 2> /dev/null || true)
  case $state in idle*|mix*|alloc*) break ;; esac
  sleep 0.2
done
case ${state:-} in
  idle*|mix*|alloc*) ;;
  *) echo "slurm_test: the node did not come up (state '${state:-none}')" >&2; exit 1 ;;
esac

# The same dataset once in this process and once as a three-task array.
extra="--set drop.max_time_s=4 --set camera.min_visible_instances=1 --spp 2 --size 80x60"
config=$src/configs/paper.yaml
# shellcheck disable=SC2086
"$bin" generate --config "$config" --scenes 4 --views 2 $extra --out "$work/one" \
  > "$work/one.log" 2>&1

cd "$work"
CAD2SKILL=$bin CONFIG=$config SCENES=4 VIEWS=2 EXTRA=$extra OUT=$work/slurm \
  sbatch --wait --array=0-2 --cpus-per-task=1 --mem=200M --time=00:20:00 \
  --output="$work/logs/generate_%a.log" "$src/docs/cluster/slurm_generate.sh" > "$work/sbatch.log"
for i in 0 1 2; do
  grep -q "shard $i/3 done" "$work/logs/generate_$i.log" || {
    echo "slurm_test: array task $i did not finish its shard" >&2; exit 1
  }
done
"$bin" finalize "$work/slurm" > "$work/finalize.log" 2>&1

if ! diff -r "$work/one" "$work/slurm" > "$work/diff.log"; then
  echo "slurm_test: the Slurm dataset differs from the single-process one:" >&2
  head -20 "$work/diff.log" >&2
  exit 1
fi
echo "slurm_test: passed: 3 array tasks on a one-node Slurm cluster, finalize, dataset" \
  "byte-identical to one process ($(find "$work/one" -type f | wc -l) files)"
