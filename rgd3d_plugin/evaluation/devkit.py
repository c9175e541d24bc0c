"""Runs the View-of-Delft devkit (vod-tudelft, installed in a separate Python) on KITTI folders.

Used by the tests and dev/benchmark_eval.py to check the 'vod' protocol against the devkit; the
devkit is never imported here (it needs numba and installs a top-level `tests` package, so it must
live in its own environment, e.g. /work/devkit_venv).
"""
import json
import os
import subprocess
import tempfile
from typing import Dict, List, Sequence, Tuple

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
        raise FileNotFoundError(f"devkit python not found: {python}")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "devkit.json")
        dirs = [os.path.abspath(d) for pair in folders for d in pair]
        proc = subprocess.run([python, "-c", _SCRIPT, out, str(repeats)] + dirs,
                              capture_output=True, text=True, timeout=timeout, cwd=tmp)
        if proc.returncode != 0:
            raise RuntimeError(f"the VoD devkit failed ({python}):\n{proc.stderr[-3000:]}")
        with open(out) as f:
            return json.load(f)
