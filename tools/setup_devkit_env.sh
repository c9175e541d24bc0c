#!/usr/bin/env bash
# Creates (once) .devkit-venv, an environment of its own for the View-of-Delft devkit (vod-tudelft 1.0.3 and
# the numba it imports without declaring), and prints its python on the last line of stdout:
#     DEVKIT_PYTHON="$(bash tools/setup_devkit_env.sh)"
# The tests in tests/evaluation/test_devkit.py find it there. Never install the devkit into .venv: it
# installs a top-level `tests` package that shadows ours. Safe to run again: it reuses what is there.
# RGD3D_DEVKIT_VENV=DIR puts the environment elsewhere (CI keeps it in the user's cache); the tests then need
# RGD3D_VOD_DEVKIT_PYTHON=DIR/bin/python.
set -euo pipefail
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${RGD3D_DEVKIT_VENV:-$REPO_ROOT/.devkit-venv}"
PYTHON="${PYTHON:-python3}"
# vod-tudelft pulls numpy, matplotlib and k3d itself (its package __init__ imports all of them).
REQS=("vod-tudelft==1.0.3" "numba==0.68.1")
STAMP="$VENV/.rgd3d_devkit_deps"
WANT="$(printf '%s\n' "${REQS[@]}")"

if [ ! -x "$VENV/bin/python" ]; then
  echo "[devkit] creating virtual environment $VENV" >&2
  "$PYTHON" -m venv "$VENV"
fi
# Run from / so that a `vod` folder in the current directory cannot stand in for the installed one.
devkit_imports() { (cd / && "$VENV/bin/python" -c "from vod.evaluation import Evaluation; import numba") >&2; }
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ] || ! devkit_imports 2>/dev/null; then
  echo "[devkit] installing ${REQS[*]}" >&2
  rm -f "$STAMP"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check "${REQS[@]}" >&2
  devkit_imports || { echo "[devkit] $VENV cannot import the devkit after installing it" >&2; exit 1; }
  printf '%s' "$WANT" > "$STAMP"
fi
echo "$VENV/bin/python"
