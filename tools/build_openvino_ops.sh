#!/usr/bin/env bash
# Builds the OpenVINO extension library (csrc/openvino/: the OpenVINO ops over the torch-free CPU cores and their
# PyTorch-frontend conversions) against the installed `openvino` wheel, in build/openvino_ops/ (release, 2 jobs),
# and puts it at rgd3d_plugin/deploy/openvino/librgd3d_openvino_ops.so. No torch needed.
#   bash tools/build_openvino_ops.sh            # the project's .venv python, else python3
#   PYTHON=/path/to/python bash tools/build_openvino_ops.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-$( [ -x .venv/bin/python ] && echo .venv/bin/python || echo python3 )}"
openvino_dir="$("$PYTHON" -c 'import openvino.utils as u; print(u.get_cmake_path())' 2>/dev/null)" || {
  echo "build_openvino_ops: $PYTHON cannot import openvino; install it first: $PYTHON -m pip install openvino" >&2
  exit 1
}
build=build/openvino_ops
cmake -S csrc/openvino -B "$build" -DCMAKE_BUILD_TYPE=Release -DOpenVINO_DIR="$openvino_dir"
cmake --build "$build" --parallel 2
mkdir -p rgd3d_plugin/deploy/openvino
cp "$build/librgd3d_openvino_ops.so" rgd3d_plugin/deploy/openvino/librgd3d_openvino_ops.so
echo "build_openvino_ops: rgd3d_plugin/deploy/openvino/librgd3d_openvino_ops.so"
