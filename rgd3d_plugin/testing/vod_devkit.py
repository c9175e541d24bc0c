"""Runs the View-of-Delft devkit (vod-tudelft 1.0.3, installed in a separate Python) on KITTI folders or boxes.

Used by the tests and the evaluator's benchmark to check the 'vod' protocol against the devkit. The
devkit is never imported here: it needs numba and installs a top-level `tests` package, so it lives in
an environment of its own, which `tools/setup_devkit_env.sh` creates as `.devkit-venv` in a checkout.
"""
import json
import os
import pathlib
import subprocess
import tempfile
from typing import Dict, List, Sequence, Tuple, Union

import numpy as np

DEVKIT_PYTHON_ENV = "RGD3D_VOD_DEVKIT_PYTHON"  # names the devkit's interpreter, overriding the default
DEVKIT_REQUIRED_ENV = "RGD3D_REQUIRE_VOD_DEVKIT"  # "1": the devkit tests fail, instead of skipping, without it
DEVKIT_SETUP_SCRIPT = "tools/setup_devkit_env.sh"

# Runs inside the devkit's interpreter: evaluates each folder pair `repeats` times (the very first
# call includes numba's JIT), keeping the devkit's stdout chatter out of the JSON.
_EVALUATE_SCRIPT = r"""
import contextlib, io, json, sys, time
from vod.evaluation.evaluate import Evaluation
out, repeats, dirs = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
runs = []
for gt_dir, result_dir in zip(dirs[0::2], dirs[1::2]):
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            result = Evaluation(test_annotation_file=gt_dir).evaluate(
                result_path=result_dir, current_class=[0, 1, 2], score_thresh=-1)
        times.append(time.perf_counter() - start)
    result = {region: {k: float(v) for k, v in row.items()} for region, row in result.items()}
    runs.append(dict(times=times, result=result))
with open(out, "w") as f:
    json.dump(runs, f)
"""

# Runs inside the devkit's interpreter: its float32 rotated BEV IoU (the KITTI kernel, CPU port).
_BEV_IOU_SCRIPT = r"""
import json, sys
import numpy as np
from vod.evaluation.rotate_iou_cpu import rotate_iou_eval
out, a, b = sys.argv[1], np.array(json.loads(sys.argv[2])), np.array(json.loads(sys.argv[3]))
with open(out, "w") as f:
    json.dump(np.asarray(rotate_iou_eval(a, b, -1), dtype=np.float64).tolist(), f)
"""


def find_devkit_python(repo_root: Union[str, pathlib.Path]) -> str:
    """The devkit's interpreter: `$RGD3D_VOD_DEVKIT_PYTHON` if set, else `<repo_root>/.devkit-venv/bin/python`.

    Args:
        repo_root: the source checkout whose `.devkit-venv` the set-up script created (the caller's
            own checkout: installed code does not know where one is).

    Returns:
        The path, which may not exist (the caller decides whether that is a skip or an error).
    """
    return os.environ.get(DEVKIT_PYTHON_ENV) or str(pathlib.Path(repo_root) / ".devkit-venv" / "bin" / "python")


def run_vod_devkit(python: str, folders: Sequence[Tuple[str, str]], repeats: int = 1,
                   timeout: float = 1800.0) -> List[Dict]:
    """Evaluates with the devkit's `Evaluation(...).evaluate(current_class=[0, 1, 2], score_thresh=-1)`.

    All folder pairs run in one devkit process, so numba compiles once.

    Args:
        python: the devkit environment's interpreter.
        folders: (gt_label_dir, result_dir) pairs; the devkit evaluates the frames of result_dir.
        repeats: evaluations to time per pair; the first of the first pair includes compilation.
        timeout: seconds.

    Returns:
        per pair, dict(times=[seconds per repeat], result={'entire_area': {...}, 'roi': {...}})
        with the devkit's keys (`Car_3d_all`, `Car_bev_all`, `Car_aos_all`, ...).

    Raises:
        FileNotFoundError: `python` does not exist.
        RuntimeError: the devkit failed (its stderr is included).
    """
    dirs = [os.path.abspath(d) for pair in folders for d in pair]
    return _run_in_devkit(python, _EVALUATE_SCRIPT, [str(repeats)] + dirs, timeout)


def devkit_bev_iou(python: str, boxes_a: np.ndarray, boxes_b: np.ndarray, timeout: float = 600.0) -> np.ndarray:
    """The devkit's own rotated BEV IoU (`rotate_iou_eval`, float32), for comparison with our exact one.

    Args:
        python: the devkit environment's interpreter.
        boxes_a: [N, 5] (x, z, l, w, ry) camera-frame BEV boxes, as the devkit passes them.
        boxes_b: [K, 5] the same.
        timeout: seconds.

    Returns:
        [N, K] float64 (values computed in float32).

    Raises:
        FileNotFoundError, RuntimeError: as `run_vod_devkit`.
    """
    args = [json.dumps(np.asarray(b, dtype=np.float64).reshape(-1, 5).tolist()) for b in (boxes_a, boxes_b)]
    return np.array(_run_in_devkit(python, _BEV_IOU_SCRIPT, args, timeout), dtype=np.float64)


def _run_in_devkit(python: str, script: str, args: List[str], timeout: float):
    """Runs `script OUT *args` in the devkit's interpreter (from a scratch folder) and returns OUT's JSON."""
    if not os.path.isfile(python):
        raise FileNotFoundError(f"devkit python not found: {python} (create it with `bash {DEVKIT_SETUP_SCRIPT}` "
                                f"or set {DEVKIT_PYTHON_ENV})")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "devkit.json")
        proc = subprocess.run([python, "-c", script, out] + args, capture_output=True, text=True, timeout=timeout,
                              cwd=tmp)
        if proc.returncode != 0:
            raise RuntimeError(f"the VoD devkit failed ({python}):\n{proc.stderr[-3000:]}")
        with open(out) as f:
            return json.load(f)
