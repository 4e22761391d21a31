#!/usr/bin/env bash
# CI: run docs/cluster/slurm_sweep.sh for real on a one-node Slurm cluster on localhost, and check
# that the merged output of the job array is byte-identical to the unsharded sweep.
#
#   bash .ci/slurm.sh            # as root (apt-get, and slurmd runs jobs as root)
#
# Installs munge and Slurm from Debian if absent (slurmctld, slurmd, slurm-client), writes a
# one-node slurm.conf in a temporary folder (no cgroups, no accounting, no systemd), starts munged,
# slurmctld and slurmd directly, and submits a small sweep (10 points x 2 seeds x 2 controllers,
# seconds of work) with slurm_sweep.sh as a 4-task array plus the dependent merge job, twice:
# first with shard 1 made to fail (the merge must be cancelled), then again (only shard 1 must
# rerun, then the merge). It then runs the same sweep unsharded and compares runs.csv,
# summary.csv and summary.json with cmp. The daemons are stopped and the temporary folder removed
# on exit, whatever happens; on failure the job states and the daemons' and jobs' logs are printed.
#
# Environment: WMR (the wmr binary; default target/release/wmr, built if absent), SHARDS (2 … 10,
# default 4), SLURM_WAIT_S (bound on the wait for the jobs, default 600), SLURMCTLD_PORT /
# SLURMD_PORT (default 6817 / 6818; change them if a Slurm already runs on this machine), KEEP=1
# (keep the temporary folder and print its path).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
SHARDS=${SHARDS:-4}
WAIT_S=${SLURM_WAIT_S:-600}
CTLD_PORT=${SLURMCTLD_PORT:-6817}
SLURMD_PORT=${SLURMD_PORT:-6818}
t0=$SECONDS

say() { echo "slurm.sh: $*"; }
die() { echo "slurm.sh: FAILED: $*" >&2; exit 1; }
case $SHARDS in [2-9] | 10) ;; *) die "SHARDS is '$SHARDS', expected 2 … 10 (the sweep has 10 points)" ;; esac

# --- install -------------------------------------------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null \
  || ! command -v munged >/dev/null; then
  say "installing munge and Slurm (Debian packages)"
  [ "$(id -u)" = 0 ] || die "Slurm is not installed and this is not root: run as root, or apt-get install slurmctld slurmd slurm-client munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends munge slurmctld slurmd slurm-client >/dev/null
fi
[ "$(id -u)" = 0 ] || die "run as root (slurmd must run as root to start jobs)"
say "Slurm $(dpkg-query -W -f='${Version}' slurmctld 2>/dev/null || echo '?'), $(munged --version 2>&1 | head -n1)"

# --- the binary ----------------------------------------------------------------------------------
WMR=${WMR:-$root/target/release/wmr}
if [ ! -x "$WMR" ]; then
  say "building $WMR"
  cargo build --release -q -p wmr-cli
fi
WMR=$(realpath "$WMR")

# --- the cluster ---------------------------------------------------------------------------------
# /tmp rather than $TMPDIR: munged refuses a socket folder that others may write (sticky is fine).
dir=$(mktemp -d /tmp/wmr-slurm.XXXXXX)
chmod 755 "$dir"
mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
chmod 755 "$dir/munge"   # munged wants its socket folder searchable by all
pids=()
ok=0
array_id='' merge_id=''

dump() {
  local f d
  # With -D a daemon copies its log file to stderr; the stderr file matters only when it died
  # before opening its log.
  for d in slurmctld slurmd; do
    [ -s "$dir/$d.log" ] || mv -f "$dir/$d.stderr" "$dir/$d.log" 2>/dev/null || true
  done
  for f in "$dir"/munged.log "$dir"/slurmctld.log "$dir"/slurmd.log "$dir"/*out/logs/*.out; do
    [ -f "$f" ] || continue
    echo "----- $f (last 60 lines)"
    tail -n 60 "$f"
  done
}

cleanup() {
  local rc=$?
  set +e
  trap '' INT TERM
  if [ "$ok" != 1 ]; then
    echo "----- diagnostics"
    if [ -n "${pids[*]:-}" ] && [ -f "$dir/slurm.conf" ]; then
      sinfo -N -l 2>&1
      squeue -l 2>&1
      scontrol show job 2>&1 | grep -E 'JobId=|JobState=|Reason=|ExitCode=' | head -n 80
      [ -z "${array_id:-}" ] || scancel "$array_id" "$merge_id" 2>/dev/null
    fi
    dump
  fi
  # Stop what this script started, by process id: slurmd first (it ends the job steps), then
  # slurmctld, then munged.
  local i
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    kill "${pids[i]}" 2>/dev/null
    for _ in $(seq 50); do kill -0 "${pids[i]}" 2>/dev/null || break; sleep 0.1; done
    kill -9 "${pids[i]}" 2>/dev/null
    wait "${pids[i]}" 2>/dev/null
  done
  if [ "${KEEP:-0}" = 1 ]; then say "kept $dir"; else rm -rf "$dir"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# A fresh munge key (1024 random bytes), readable by root only, and a munged on its own socket.
head -c 1024 /dev/urandom >"$dir/munge/munge.key"
chmod 400 "$dir/munge/munge.key"
munged --foreground --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
  --pid-file="$dir/munge/munged.pid" --seed-file="$dir/munge/munged.seed" \
  --log-file="$dir/munged.log" 2>>"$dir/munged.log" &
pids+=($!)
for _ in $(seq 100); do [ -S "$dir/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$dir/munge/munge.socket" ] || die "munged did not create its socket within 10 s"

cpus=$(nproc)
export SLURM_CONF=$dir/slurm.conf
cat >"$SLURM_CONF" <<EOF
# One-node Slurm for CI (written by .ci/slurm.sh): no cgroups, no accounting, no systemd.
ClusterName=wmrci
SlurmctldHost=localhost
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MailProg=/bin/true
# Trust this file's CPU count instead of draining a node whose probed layout differs.
SlurmdParameters=config_overrides
ReturnToService=2
SlurmdTimeout=60
InactiveLimit=0
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=ci Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D -c -f "$SLURM_CONF" >"$dir/slurmctld.stderr" 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" >"$dir/slurmd.stderr" 2>&1 &
pids+=($!)

say "waiting for the node to be idle (at most 60 s)"
state=""
for _ in $(seq 120); do
  for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null || die "a daemon exited (pid $p)"; done
  state=$(sinfo -h -N -n localhost -o '%t' 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || die "node localhost not idle after 60 s (state: '${state:-no answer from slurmctld}')"
say "cluster up: $(sinfo -h -N -o '%N %t %c CPUs') after $((SECONDS - t0)) s"

# --- the sweep -----------------------------------------------------------------------------------
# 5 random payloads x 2 grid speeds = 10 points, 2 seeds, 2 controllers, 3 s each: 40 runs. 10
# points over 4 shards gives shards of 3, 3, 2 and 2 points (round-robin).
# A space and a quote in the paths: the job scripts must quote them.
sweep="$dir/ci sweep.toml"
cat >"$sweep" <<'EOF'
description = "CI: Slurm array sweep (random payload x reference speed, 2 seeds)."
seed = 13
seeds = 2
samples = 5
controllers = ["kinematic_pd", "computed_torque"]

[base]
name = "slurm_ci"
[base.simulation]
duration = 3.0
[base.reference]
kind = "line"
speed = 0.5
[[base.disturbance]]
kind = "payload"
time = 0.0
mass = 5.0
offset = 0.05

[[axis]]
key = "disturbance[0].mass"
name = "payload_kg"
dist = "uniform"
min = 0.5
max = 15.0

[[axis]]
key = "reference.speed"
name = "speed"
values = [0.3, 0.6]
EOF

out="$dir/it's out"
# submit WMR: run slurm_sweep.sh as a user would (PARTITION and EXTRA exercised), read the ids.
submit() {
  local submitted
  submitted=$(cd "$dir" && WMR="$1" CPUS=1 TIME=00:10:00 PARTITION=ci EXTRA="--nice=0 --comment=wmr-ci" \
    bash "$root/docs/cluster/slurm_sweep.sh" "$sweep" "$out" "$SHARDS")
  echo "$submitted"
  array_id=$(sed -n 's/^submitted job array \([0-9][0-9]*\) .* merge job \([0-9][0-9]*\)$/\1/p' <<<"$submitted")
  merge_id=$(sed -n 's/^submitted job array \([0-9][0-9]*\) .* merge job \([0-9][0-9]*\)$/\2/p' <<<"$submitted")
  if [ -z "$array_id" ] || [ -z "$merge_id" ]; then
    die "could not read the job ids from slurm_sweep.sh's output"
  fi
}
# wait_jobs LIMIT_S FAIL_FAST: until neither job is queued or running; sets $states.
wait_jobs() {
  local deadline=$((SECONDS + $1)) failed
  say "waiting for jobs $array_id (array) and $merge_id (merge), at most $1 s"
  while [ -n "$(squeue -h -j "$array_id,$merge_id" -o '%i' 2>/dev/null)" ]; do
    [ "$SECONDS" -lt "$deadline" ] || die "jobs still queued or running after $1 s"
    if [ "$2" = 1 ]; then
      # Stop at the first failed task instead of waiting for the merge to be cancelled.
      failed=$(scontrol -o show job "$array_id" 2>/dev/null \
        | grep -Eo 'ArrayTaskId=[0-9]+ .*JobState=(FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE)' \
        | sed 's/ .*JobState=/ /' | paste -sd, || true)
      [ -z "$failed" ] || die "array task(s) failed: $failed"
    fi
    sleep 1
  done
  # No accounting: slurmctld keeps finished jobs for MinJobAge seconds.
  states=$(scontrol -o show job "$array_id" 2>/dev/null; scontrol -o show job "$merge_id" 2>/dev/null)
}
show_states() {
  awk '{ l = ""; for (k = 1; k <= NF; k++) if ($k ~ /^(JobId|ArrayTaskId|JobName|JobState|Reason|ExitCode)=/) l = l " " $k; print " " l }' <<<"$states"
}

# 1. A task that fails (shard 1, injected by a wrapper around wmr): the merge job must be
#    cancelled rather than left pending for ever, and the other shards must be complete.
{
  echo '#!/bin/sh'
  echo 'case " $* " in *" --shard 1/"*) echo "injected failure of shard 1" >&2; exit 9 ;; esac'
  echo "exec $(printf '%q' "$WMR") \"\$@\""
} >"$dir/wmr-failing-shard-1"
chmod +x "$dir/wmr-failing-shard-1"
say "1. a failing task: $SHARDS shards, shard 1 fails"
submit "$dir/wmr-failing-shard-1"
wait_jobs 60 0
if ! grep -q "JobName=wmr-merge .*JobState=CANCELLED Reason=DependencyNeverSatisfied" <<<"$states" \
  || ! grep -q "ArrayTaskId=1 .*JobState=FAILED .*ExitCode=9:0" <<<"$states" \
  || [ "$(grep -c 'JobName=wmr-sweep .*JobState=COMPLETED .*ExitCode=0:0' <<<"$states")" != $((SHARDS - 1)) ]; then
  show_states
  die "expected task 1 FAILED (exit 9), the other tasks COMPLETED and the merge CANCELLED (DependencyNeverSatisfied)"
fi
[ ! -e "$out/merged/runs.csv" ] || die "a merge ran although shard 1 failed"
touch "$dir/after-1"
say "   task 1 failed, the merge job was cancelled, the other $((SHARDS - 1)) shards completed"

# 2. The same command again, with wmr itself: only shard 1 runs again, then the merge.
say "2. the same submission again"
submit "$WMR"
wait_jobs "$WAIT_S" 1
n_ok=$(grep -c 'JobState=COMPLETED .*ExitCode=0:0' <<<"$states" || true)
if [ "$n_ok" != $((SHARDS + 1)) ]; then
  show_states
  die "$n_ok of $((SHARDS + 1)) jobs (array tasks + merge) completed with exit code 0"
fi
for ((i = 0; i < SHARDS; i++)); do
  f=$out/shards/runs.shard-$i-of-$SHARDS.csv
  if [ "$i" = 1 ]; then
    [ "$f" -nt "$dir/after-1" ] || die "shard 1 was not rerun"
  else
    [ ! "$f" -nt "$dir/after-1" ] || die "shard $i, complete after the first submission, was rewritten"
  fi
done
say "   shard 1 ran again, the complete shards were not rewritten, the merge job completed (exit 0) after $((SECONDS - t0)) s"

# --- the reference: the same sweep, unsharded, with the same binary -------------------------------
"$WMR" sweep "$sweep" --out "$dir/full" --threads 1 --quiet
for f in runs.csv summary.csv summary.json; do
  [ -s "$out/merged/$f" ] || die "the merge job wrote no $out/merged/$f"
  cmp "$out/merged/$f" "$dir/full/$f" || die "merged/$f differs from the unsharded run's $f"
done
# Each task ran its own shard: only points with index % SHARDS == i, and every one of them.
for ((i = 0; i < SHARDS; i++)); do
  f=$out/shards/runs.shard-$i-of-$SHARDS.csv
  [ -s "$f" ] || die "shard $i wrote no $f"
  awk -F, -v i="$i" -v n="$SHARDS" 'NR == 1 && !/shard=[0-9]+\/[0-9]+$/ { bad = 1 }
    NR > 2 { if ($1 % n != i) bad = 1; seen[$1] = 1 }
    END { for (p = i; p < 10; p += n) if (!(p in seen)) bad = 1; exit bad }' "$f" \
    || die "$f does not hold exactly the points with index % $SHARDS == $i"
done
rows=$(($(wc -l <"$dir/full/runs.csv") - 2))
[ "$rows" = 40 ] || die "the unsharded runs.csv has $rows runs, expected 10 points x 2 seeds x 2 controllers = 40"
ok=1
say "OK: $(sinfo --version), $SHARDS-task job array + dependent merge job from docs/cluster/slurm_sweep.sh;"
say "    a failed task cancels the merge, and resubmitting reruns only that shard;"
say "    merged runs.csv ($rows runs), summary.csv and summary.json byte-identical to the unsharded sweep ($((SECONDS - t0)) s in all)"
