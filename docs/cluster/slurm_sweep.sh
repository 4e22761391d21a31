#!/usr/bin/env bash
# Run a wmr sweep on a Slurm cluster: one shard per task of a job array, then a merge job that
# starts when every shard has succeeded. Docs: docs/cluster/README.md, docs/sweeps.md ("Shards
# and merge"). CI runs this file on a one-node Slurm (.ci/slurm.sh).
#
#   bash docs/cluster/slurm_sweep.sh SWEEP.toml OUT_DIR [SHARDS]
#
#   SWEEP.toml  the sweep file (or a built-in example name); its base scenario must be readable
#               from every node
#   OUT_DIR     a folder on a file system every node sees; receives shards/runs.shard-I-of-N.csv,
#               logs/, and merged/{runs.csv,summary.csv,summary.json} (the sweep's folders, shards/
#               and merged/, are wmr's own; logs/ is Slurm's)
#   SHARDS      number of array tasks (default 16)
#
# Environment: WMR (the wmr binary, default `wmr`), CPUS (cores per task, default 4), TIME (wall
# limit per task, default 02:00:00), PARTITION (optional), EXTRA (more sbatch options, separated
# by spaces). Paths may contain spaces and quotes.
#
# Each task runs
#   wmr sweep SWEEP.toml --out OUT_DIR/shards --shard $SLURM_ARRAY_TASK_ID/SHARDS --threads $SLURM_CPUS_PER_TASK
# Shards are 0-based, like the array index (--array=0-(SHARDS-1)). A task that is preempted and
# requeued (--requeue), or resubmitted by hand, resumes its shard's .partial file and redoes
# nothing finished; a task whose shard is already complete exits at once. If a task fails, the
# merge job is cancelled (--kill-on-invalid-dep); running this script again then redoes only the
# missing shards and the merge.
set -euo pipefail

usage="usage: slurm_sweep.sh SWEEP.toml OUT_DIR [SHARDS]"
SWEEP=${1:?$usage}
OUT=${2:?$usage}
SHARDS=${3:-16}
WMR=${WMR:-wmr}
CPUS=${CPUS:-4}
TIME=${TIME:-02:00:00}
read -ra opts <<<"${EXTRA:-}"   # EXTRA: options separated by spaces
[ -z "${PARTITION:-}" ] || opts+=(--partition="$PARTITION")

case $SHARDS in '' | *[!0-9]* | 0*) echo "slurm_sweep.sh: SHARDS is '$SHARDS', expected an integer >= 1" >&2; exit 2 ;; esac

mkdir -p "$OUT/logs"
# Fail early on a bad sweep file (exit code 2, message on stderr) instead of in every task.
"$WMR" sweep "$SWEEP" --check

# The job scripts, with every path quoted for the shell that runs them (spaces, quotes).
q() { printf '%q ' "$@"; }
array_id=$(sbatch --parsable "${opts[@]}" \
  --job-name=wmr-sweep --array="0-$((SHARDS - 1))" --cpus-per-task="$CPUS" --time="$TIME" --requeue \
  --output="$OUT/logs/shard-%a.out" \
  --wrap="exec $(q "$WMR" sweep "$SWEEP" --out "$OUT/shards")--shard \"\$SLURM_ARRAY_TASK_ID/$SHARDS\" --threads \"\$SLURM_CPUS_PER_TASK\" --quiet")

files=()
for ((i = 0; i < SHARDS; i++)); do files+=("$OUT/shards/runs.shard-$i-of-$SHARDS.csv"); done
# --kill-on-invalid-dep: when a shard fails, the merge is cancelled instead of pending for ever
# (DependencyNeverSatisfied). Then run this script again: complete shards exit at once.
merge_id=$(sbatch --parsable "${opts[@]}" \
  --job-name=wmr-merge --dependency="afterok:$array_id" --kill-on-invalid-dep=yes \
  --cpus-per-task=1 --time=01:00:00 --output="$OUT/logs/merge.out" \
  --wrap="exec $(q "$WMR" sweep merge "$OUT/merged" "${files[@]}")")

echo "submitted job array $array_id ($SHARDS shards of $SWEEP) and merge job $merge_id"
echo "results: $OUT/merged/runs.csv, $OUT/merged/summary.csv (squeue -j $array_id,$merge_id)"
