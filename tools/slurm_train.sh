#!/usr/bin/env bash
# Training under slurm: bash tools/slurm_train.sh PARTITION JOB_NAME CONFIG WORK_DIR [train.py args ...]
# GPUS (total, default 8), GPUS_PER_NODE (default 8), CPUS_PER_TASK (default 5) and SRUN_ARGS tune it.
# GPUS=0 runs CPU-only tasks (gloo), NTASKS of them (default 2).
set -euo pipefail
if [ "$#" -lt 4 ]; then
  echo "usage: $0 PARTITION JOB_NAME CONFIG WORK_DIR [tools/train.py arguments ...]" >&2
  exit 2
fi
PARTITION=$1
JOB_NAME=$2
CONFIG=$3
WORK_DIR=$4
shift 4
GPUS=${GPUS:-8}
GPUS_PER_NODE=${GPUS_PER_NODE:-8}
CPUS_PER_TASK=${CPUS_PER_TASK:-5}
SRUN_ARGS=${SRUN_ARGS:-}
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PYTHONPATH="$REPO_ROOT${PYTHONPATH:+:$PYTHONPATH}"
# The OpenMP thread policy (rgd3d_plugin/runtime/threads.py), exported before torch is imported.
THREAD_POLICY="$(python -m rgd3d_plugin.runtime.threads)"
eval "$THREAD_POLICY"
if [ "$GPUS" -gt 0 ]; then
  RESOURCES=(--gres="gpu:$GPUS_PER_NODE" --ntasks="$GPUS" --ntasks-per-node="$GPUS_PER_NODE")
else
  RESOURCES=(--ntasks="${NTASKS:-2}")
fi
# shellcheck disable=SC2086
srun -p "$PARTITION" --job-name="$JOB_NAME" "${RESOURCES[@]}" --cpus-per-task="$CPUS_PER_TASK" \
  --kill-on-bad-exit=1 $SRUN_ARGS \
  python -u "$REPO_ROOT/tools/train.py" "$CONFIG" --work-dir="$WORK_DIR" --launcher slurm "$@"
