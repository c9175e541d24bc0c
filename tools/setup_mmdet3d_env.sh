#!/usr/bin/env bash
# Creates (once) the interoperability test environment .mmdet3d-venv: the real MMDetection3D 1.4 stack
# (torch 2.13.0 CPU, mmengine 0.10.7, mmcv 2.1.0 with its compiled ops, mmdet 3.3.0, mmdet3d 1.4.0) plus
# this repository (editable, op library built against this environment's torch). The project's own .venv
# never gets mmcv, mmdet or mmdet3d. Safe to run again: it reuses what is there.
#
# mmcv 2.1.0 is source-only on the package index: the wheel in ../shared/wheels/ is used when it is there
# and fits this Python, otherwise mmcv is compiled from its source distribution (11 to 20 minutes on 2 cores).
# Run the interop tests with: .mmdet3d-venv/bin/python -m pytest tests/interop
set -euo pipefail
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${RGD3D_MMDET3D_VENV:-$REPO_ROOT/.mmdet3d-venv}"
PYTHON="${PYTHON:-python3}"
WHEELS="${RGD3D_WHEELS:-$REPO_ROOT/../shared/wheels}"
PIP=(python -m pip install -q --disable-pip-version-check)

# numpy < 2: mmdet3d 1.4 and numba's older releases need the 1.x ABI; setuptools < 81: mmengine's
# `package::` config lookups need pkg_resources. Everything else is what mmdet 3.3 and mmdet3d 1.4 import
# at module level (mmdet3d's own requirement pins would pull mmdet < 3.3 and open3d, hence --no-deps below).
BASE=("torch==2.13.0" "mmengine==0.10.7" "numpy<2" "setuptools>=77.0.3,<81" "wheel" "ninja"
      "pytest" "pytest-xdist" "hypothesis" "pyyaml")
MODULE_LEVEL=("pycocotools" "scipy" "shapely" "six" "terminaltables" "tqdm" "networkx" "numba" "plyfile"
              "scikit-image" "trimesh" "matplotlib" "nuscenes-devkit" "lyft-dataset-sdk")
OPENMMLAB=("mmdet==3.3.0" "mmdet3d==1.4.0")
STAMP="$VENV/.rgd3d_mmdet3d_deps"
WANT="$(printf '%s\n' "${BASE[@]}" "${MODULE_LEVEL[@]}" "${OPENMMLAB[@]}" "mmcv==2.1.0")"

if [ "$VENV" = "$REPO_ROOT/.venv" ]; then
  echo "[mmdet3d-env] refusing to install mmcv/mmdet/mmdet3d into the project's .venv" >&2
  exit 1
fi
if [ ! -x "$VENV/bin/python" ]; then
  echo "[mmdet3d-env] creating virtual environment $VENV"
  "$PYTHON" -m venv "$VENV"
fi
# shellcheck disable=SC1091
source "$VENV/bin/activate"
cd "$REPO_ROOT"

if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ]; then
  echo "[mmdet3d-env] installing torch, mmengine and mmdet3d's module-level imports"
  # One resolver run, so that numpy < 2 holds for every package (opencv, numba, scikit-image, ...).
  "${PIP[@]}" "${BASE[@]}" "${MODULE_LEVEL[@]}"
  if ! python -c "import mmcv, mmcv.ops" 2>/dev/null || [ "$(python -c 'import mmcv; print(mmcv.__version__)')" != "2.1.0" ]; then
    tag="cp$(python -c 'import sys; print(f"{sys.version_info[0]}{sys.version_info[1]}")')"
    wheel="$(ls "$WHEELS"/mmcv-2.1.0-"$tag"-"$tag"-linux_x86_64.whl 2>/dev/null | head -n 1 || true)"
    if [ -n "$wheel" ]; then
      echo "[mmdet3d-env] installing mmcv 2.1.0 from $wheel"
      "${PIP[@]}" --no-deps "$wheel"
      "${PIP[@]}" addict packaging Pillow yapf opencv-python "numpy<2"
    else
      echo "[mmdet3d-env] no prebuilt mmcv 2.1.0 wheel for $tag in $WHEELS: compiling it from source (11-20 minutes)"
      MMCV_WITH_OPS=1 FORCE_CUDA=0 "${PIP[@]}" --no-build-isolation "mmcv==2.1.0" "numpy<2"
    fi
  fi
  echo "[mmdet3d-env] installing mmdet 3.3.0 and mmdet3d 1.4.0 (--no-deps)"
  "${PIP[@]}" --no-deps "${OPENMMLAB[@]}"
  printf '%s' "$WANT" > "$STAMP"
fi

# Redone for an install older than the start-up hook (rgd3d_plugin_startup.pth): mmdet3d's tools/train.py
# reads a `rgd3d_plugin::` base before the config's custom_imports run.
if ! (cd / && python -c "import rgd3d_plugin, sys; sys.exit(0 if rgd3d_plugin.__file__.startswith('$REPO_ROOT/') and 'rgd3d_plugin_startup' in sys.modules else 1)") 2>/dev/null; then
  echo "[mmdet3d-env] installing rgd3d_plugin (editable)"
  # Without the op library (setup.py: RGD3D_WITH_OPS): it is built or reused in place below.
  RGD3D_WITH_OPS=0 "${PIP[@]}" --no-build-isolation --no-deps -e .
fi
# The op library in place (tools/setup_env.sh builds it for .venv) is reused when it is newer than every source
# and was built against this environment's torch release (the same ABI); otherwise it is built here, with a
# ninja state of this environment's own so that the two environments' builds stay incremental.
if [ -f rgd3d_plugin/_C.so ] && [ -z "$(find csrc setup.py -type f -newer rgd3d_plugin/_C.so | head -n 1)" ] \
    && python -c "import sys, torch, rgd3d_plugin.ops as o; i = o.build_info(); sys.exit(0 if i['compiled'] and i['built_with_torch'] == torch.__version__.split('+')[0] else 1)" 2>/dev/null; then
  echo "[mmdet3d-env] the op library in place is up to date and built against this torch: reused"
else
  echo "[mmdet3d-env] building the op library against this environment's torch"
  python setup.py -q build_ext --inplace --build-temp "$VENV/build" > "$VENV/.build.log" 2>&1 \
    || { cat "$VENV/.build.log"; exit 1; }
fi
python - <<'EOF'
import mmcv, mmdet, mmdet3d, mmengine, numpy, torch
import mmcv.ops  # noqa: F401  (the compiled ops mmdet3d's Voxelization needs)
import rgd3d_plugin.ops as ops
print(f"[mmdet3d-env] torch {torch.__version__}, numpy {numpy.__version__}, mmengine {mmengine.__version__}, "
      f"mmcv {mmcv.__version__}, mmdet {mmdet.__version__}, mmdet3d {mmdet3d.__version__}; "
      f"rgd3d_plugin backends: {ops.build_info()}")
EOF
