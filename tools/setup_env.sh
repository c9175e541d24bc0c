#!/usr/bin/env bash
# Creates (once) and activates the project's virtual environment in .venv, then builds the op library.
# Sourced by tools/test.sh and tools/demo.sh; safe to run again: it reuses what is there.
set -euo pipefail
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${RGD3D_VENV:-$REPO_ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
# Pinned: an unpinned torch pulls a multi-GB CUDA build; setuptools >= 81 lacks pkg_resources (mmengine needs it).
TORCH_SPEC="${RGD3D_TORCH_SPEC:-torch==2.13.0}"
REQS=("$TORCH_SPEC" "numpy" "scipy" "pyyaml" "mmengine==0.10.7" "setuptools>=77.0.3,<81" "wheel" "ninja"
      "pytest" "pytest-xdist" "hypothesis" "matplotlib" "ruff==0.17.5"
      # The `openvino` extra (pyproject.toml), so that the OpenVINO export is built and tested too.
      "openvino==2026.5.1" "nncf==3.4.0")
STAMP="$VENV/.rgd3d_deps"
WANT="$(printf '%s\n' "${REQS[@]}")"

if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating virtual environment $VENV"
  "$PYTHON" -m venv "$VENV"
fi
# shellcheck disable=SC1091
source "$VENV/bin/activate"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ]; then
  echo "[setup] installing dependencies"
  # The bytecode on all cores, where pip would compile it on one. It must be there: where PYTHONDONTWRITEBYTECODE
  # is set, Python never writes it, and every process would compile torch's modules again. As pip does, a file
  # that is not valid Python (a template) is left out, hence `|| true`.
  python -m pip install -q --disable-pip-version-check --no-compile "${REQS[@]}"
  python -m compileall -q -j 0 "$(python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" \
    > /dev/null || true
  printf '%s' "$WANT" > "$STAMP"
fi
cd "$REPO_ROOT"
# Checked from / so that the source tree on sys.path does not hide a missing install; an install older than the
# start-up hook (rgd3d_plugin_startup.pth, docs/drop_in.md) is redone.
if ! (cd / && python -c "import rgd3d_plugin, sys; sys.exit(0 if rgd3d_plugin.__file__.startswith('$REPO_ROOT/') and 'rgd3d_plugin_startup' in sys.modules else 1)") 2>/dev/null; then
  echo "[setup] installing rgd3d_plugin (editable)"
  # Without the op library (setup.py: RGD3D_WITH_OPS): the in-place build below compiles it once.
  RGD3D_WITH_OPS=0 python -m pip install -q --disable-pip-version-check --no-build-isolation --no-deps -e .
fi
# Incremental (ninja): recompiles only what changed in csrc/.
echo "[setup] building the op library"
python setup.py -q build_ext --inplace > "$REPO_ROOT/.build.log" 2>&1 || { cat "$REPO_ROOT/.build.log"; exit 1; }
python -c "import rgd3d_plugin.ops as o; print('[setup] compiled backends:', o.build_info())"
echo "[setup] building the OpenVINO extension ops"
bash tools/build_openvino_ops.sh > "$REPO_ROOT/.build_openvino.log" 2>&1 || { cat "$REPO_ROOT/.build_openvino.log"; exit 1; }
# The package's own bytecode (an editable install: pip compiled none of it), for the same reason; a module changed
# later is compiled again where it is imported, and here on the next run.
python -m compileall -q -j 0 rgd3d_plugin rgd3d_plugin_startup.py > /dev/null
