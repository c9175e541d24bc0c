"""Runs the View-of-Delft devkit (vod-tudelft 1.0.3, installed in a separate Python) on KITTI folders.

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

DEVKIT_PYTHON_ENV = "RGD3D_VOD_DEVKIT_PYTHON"  # names the devkit's interpreter, overriding the default
DEVKIT_REQUIRED_ENV = "RGD3D_REQUIRE_VOD_DEVKIT"  # "1": the devkit tests fail, instead of skipping, without it
DEVKIT_SETUP_SCRIPT = "tools/setup_devkit_env.sh"

# Runs inside the devkit's interpreter: evaluates each folder pair `repeats` times (the very first
# call includes numba's JIT), keeping the devkit's stdout chatter out of the JSON.
_SCRIPT = r"""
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
    if not os.path.isfile(python):
        raise FileNotFoundError(f"devkit python not found: {python} (create it with `bash {DEVKIT_SETUP_SCRIPT}` "
                                f"or set {DEVKIT_PYTHON_ENV})")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "devkit.json")
        dirs = [os.path.abspath(d) for pair in folders for d in pair]
        proc = subprocess.run([python, "-c", _SCRIPT, out, str(repeats)] + dirs,
                              capture_output=True, text=True, timeout=timeout, cwd=tmp)
        if proc.returncode != 0:
            raise RuntimeError(f"the VoD devkit failed ({python}):\n{proc.stderr[-3000:]}")
        with open(out) as f:
            return json.load(f)
