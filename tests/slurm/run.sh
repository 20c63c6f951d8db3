#!/usr/bin/env bash
# Integration test of scripts/slurm-sweep.sh on a real one-node Slurm cluster that this
# script starts itself (munged, slurmctld, slurmd, all as root, all state in a temporary
# folder, all stopped on exit). It submits a sharded sweep of tests/data/slurm_tiny.toml,
# waits for the merge job and checks that the merged runs.csv and summary.csv are
# byte-identical to those of an unsharded `spillsense sweep` of the same scenario and
# seeds.
#
#   tests/slurm/run.sh            # SKIP (exit 0) when Slurm or munge is not installed
#   SLURM_TEST_REQUIRED=1 tests/slurm/run.sh   # fail instead of skipping (CI stage 2)
#
# SPILLSENSE=path/to/spillsense picks the binary; by default it is built with
# `cargo build --profile test` (the artifacts `cargo test` already built).
# Needs: slurmctld slurmd sbatch scontrol scancel (Debian: slurm-wlm), munged mungekey
# (munge).
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
required=${SLURM_TEST_REQUIRED:-0}

skip() {
  if [ "$required" = 1 ]; then
    echo "slurm test: FAILED: $* (SLURM_TEST_REQUIRED=1)" >&2
    exit 1
  fi
  echo "slurm test: SKIP: $*"
  exit 0
}
for t in munged mungekey slurmctld slurmd sbatch scontrol scancel; do
  command -v "$t" >/dev/null 2>&1 || skip "$t not installed (apt-get install slurm-wlm munge)"
done
[ "$(id -u)" = 0 ] || skip "needs root: slurmd starts the jobs"

if [ -z "${SPILLSENSE:-}" ]; then
  (cd "$repo" && cargo build --quiet --profile test --bin spillsense)
  SPILLSENSE=$repo/target/debug/spillsense
fi
export SPILLSENSE
[ -x "$SPILLSENSE" ] || { echo "slurm test: no binary $SPILLSENSE" >&2; exit 1; }

seeds=4 shards=3
scenario=$repo/tests/data/slurm_tiny.toml
flags=(--jitter-uav-m 5) # passed through to every shard, and to the reference sweep

tmp=$(mktemp -d "${TMPDIR:-/tmp}/spillsense-slurm.XXXXXX")
chmod 700 "$tmp"
pids=()
jobs_submitted=()
cleanup() {
  local rc=$?
  set +e
  if [ ${#jobs_submitted[@]} -gt 0 ]; then
    scancel "${jobs_submitted[@]}" 2>/dev/null
    # Let slurmd end the job steps before it is stopped itself.
    for _ in $(seq 1 20); do
      scontrol -o show job 2>/dev/null | grep -qE 'JobState=(RUNNING|COMPLETING)' || break
      sleep 0.5
    done
  fi
  for ((k = ${#pids[@]} - 1; k >= 0; k--)); do kill "${pids[k]}" 2>/dev/null; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
  if [ "$rc" != 0 ]; then
    for log in "$tmp"/log/*.log "$tmp"/out/slurm/*.log; do
      [ -f "$log" ] && { echo "---- $log"; tail -n 30 "$log"; }
    done >&2
  fi
  rm -rf "$tmp"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

mkdir -p "$tmp"/{munge,log,state,spool}
chmod 700 "$tmp"/munge

# munge: a fresh key, its socket in the temporary folder.
mungekey --create --keyfile="$tmp/munge/munge.key" >/dev/null 2>&1 ||
  { dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none; }
chmod 400 "$tmp/munge/munge.key"
socket=$tmp/munge/munge.socket
munged --foreground --force --key-file="$tmp/munge/munge.key" --socket="$socket" \
  --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/munged.seed" \
  --log-file="$tmp/log/munged.log" >>"$tmp/log/munged.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 50); do [ -S "$socket" ] && break; sleep 0.1; done
[ -S "$socket" ] || { echo "slurm test: munged did not start" >&2; exit 1; }

# slurm.conf: this host as the only node, with the CPUs and memory slurmd detects.
host=$(hostname -s)
node=$(slurmd -C | head -n 1)
case "$node" in NodeName=*) ;; *) echo "slurm test: slurmd -C printed \`$node\`" >&2; exit 1 ;; esac
node=${node/NodeName=$host/NodeName=$host NodeAddr=127.0.0.1}
port=$((20000 + ($$ % 10000) * 2))
export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=spillsense-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
MinJobAge=600
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
$node State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -i -f "$SLURM_CONF" >>"$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" >>"$tmp/log/slurmd.out" 2>&1 &
pids+=($!)
up=0
for _ in $(seq 1 120); do
  if scontrol -o show node "$host" 2>/dev/null | grep -qE 'State=IDLE'; then up=1; break; fi
  sleep 0.5
done
[ "$up" = 1 ] || { echo "slurm test: node $host did not come up" >&2; scontrol show node >&2 || true; exit 1; }
echo "slurm test: one-node cluster up ($node)"

# The sharded sweep on Slurm.
out=$tmp/out
submitted=$("$repo/scripts/slurm-sweep.sh" "$scenario" --seeds "$seeds" --shards "$shards" \
  --out "$out" "${flags[@]}")
echo "$submitted"
array=$(sed -n 's/^array_job=\([0-9][0-9]*\)$/\1/p' <<<"$submitted")
merge=$(sed -n 's/^merge_job=\([0-9][0-9]*\)$/\1/p' <<<"$submitted")
[ -n "$array" ] && [ -n "$merge" ] || { echo "slurm test: no job ids printed" >&2; exit 1; }
jobs_submitted=("$array" "$merge")

# The unsharded reference, meanwhile, outside Slurm.
"$SPILLSENSE" --quiet sweep "$scenario" --seeds "$seeds" --out "$tmp/ref" "${flags[@]}" >/dev/null

state=""
for _ in $(seq 1 600); do
  state=$(scontrol -o show job "$merge" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
  case "$state" in
    COMPLETED) break ;;
    FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE)
      echo "slurm test: merge job $merge ended $state" >&2
      scontrol -o show job "$array" >&2 || true
      exit 1
      ;;
  esac
  sleep 1
done
[ "$state" = COMPLETED ] || { echo "slurm test: merge job $merge still $state after 600 s" >&2; exit 1; }
# Every array task ran on Slurm and wrote its shard.
for ((i = 0; i < shards; i++)); do
  [ -s "$out/shard-$i/runs.csv" ] || { echo "slurm test: shard $i wrote no runs.csv" >&2; exit 1; }
done
tasks=$(scontrol -o show job "$array" | grep -c 'JobState=COMPLETED' || true)
[ "$tasks" = "$shards" ] || { echo "slurm test: $tasks of $shards array tasks COMPLETED" >&2; exit 1; }

for f in runs.csv summary.csv; do
  cmp "$tmp/ref/$f" "$out/$f" || { echo "slurm test: merged $f differs from the unsharded sweep" >&2; exit 1; }
done
rows=$(($(wc -l <"$out/runs.csv") - 1))
echo "slurm test: passed: $shards shard tasks (job array $array) and merge job $merge;" \
  "merged runs.csv ($rows runs) and summary.csv byte-identical to the unsharded sweep"
