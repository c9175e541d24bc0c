#!/usr/bin/env bash
# Distributed training on one machine: bash tools/dist_train.sh CONFIG NUM_PROCS [train.py args ...]
# One process per GPU (NCCL), or NUM_PROCS CPU processes (gloo) when there is no GPU. torchrun gives each
# process one OpenMP thread unless OMP_NUM_THREADS is set.
# NNODES, NODE_RANK, MASTER_ADDR and PORT extend it to several machines (run it on each).
set -euo pipefail
if [ "$#" -lt 2 ]; then
  echo "usage: $0 CONFIG NUM_PROCS [tools/train.py arguments ...]" >&2
  exit 2
fi
CONFIG=$1
NPROCS=$2
shift 2
NNODES=${NNODES:-1}
NODE_RANK=${NODE_RANK:-0}
PORT=${PORT:-29500}
MASTER_ADDR=${MASTER_ADDR:-127.0.0.1}
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PYTHONPATH="$REPO_ROOT${PYTHONPATH:+:$PYTHONPATH}"
# The OpenMP thread policy (rgd3d_plugin/runtime/threads.py), exported before torch is imported.
THREAD_POLICY="$(python -m rgd3d_plugin.runtime.threads)"
eval "$THREAD_POLICY"
exec python -m torch.distributed.run \
  --nnodes="$NNODES" --node_rank="$NODE_RANK" --master_addr="$MASTER_ADDR" \
  --nproc_per_node="$NPROCS" --master_port="$PORT" \
  "$REPO_ROOT/tools/train.py" "$CONFIG" --launcher pytorch "$@"
