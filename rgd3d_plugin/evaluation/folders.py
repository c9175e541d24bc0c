"""Evaluating a folder of KITTI result files against a label folder (both read with `datasets.kitti_io`,
whose `write_kitti_result` writes such files)."""
import os
from typing import Dict, Optional, Sequence

import numpy as np

from rgd3d_plugin.datasets.kitti_io import read_label

from .kitti_eval import kitti_eval
from .protocols import get_protocol


def _read(path: str, what: str) -> Dict[str, np.ndarray]:
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{what} file missing: {path}")
    return read_label(path, detections=what == "result")


def evaluate_kitti_folders(gt_label_dir: str, result_dir: str, protocol: str = "vod",
                           frame_ids: Optional[Sequence[str]] = None, classes: Optional[Sequence[str]] = None,
                           **protocol_options) -> Dict:
    """Evaluates a folder of KITTI result files against a label folder.

    Args:
        gt_label_dir: folder of `<frame>.txt` ground-truth labels (all lines, DontCare included).
        result_dir: folder of `<frame>.txt` detections, 16 fields per line (the last the score).
        protocol: 'vod', 'tj4d' or 'kitti'.
        frame_ids: frames to evaluate; default: every `*.txt` in `result_dir` (as the VoD devkit).
        classes: classes to evaluate (default: the protocol's).
        **protocol_options: `vod_devkit_1_0_3` ('vod') or `tj4d_overall_map` ('tj4d'); see `kitti_eval`.

    Returns:
        The `kitti_eval` dict.

    Raises:
        FileNotFoundError: a folder, or a frame's label or result file, is missing (named).
        ValueError: a malformed line (file and line named), an empty frame list, an unknown
            protocol, option, option value or class.
    """
    get_protocol(protocol, **protocol_options).check_classes(classes)  # fail before reading any file
    for folder, what in ((gt_label_dir, "ground-truth label"), (result_dir, "result")):
        if not os.path.isdir(folder):
            raise FileNotFoundError(f"{what} folder not found: {folder}")
    if frame_ids is None:
        frame_ids = sorted(f[:-4] for f in os.listdir(result_dir) if f.endswith(".txt"))
    frame_ids = [str(f) for f in frame_ids]
    if not frame_ids:
        raise ValueError(f"no frames to evaluate: {result_dir} has no .txt result files")
    gt = [_read(os.path.join(gt_label_dir, f"{f}.txt"), "ground-truth label") for f in frame_ids]
    dt = [_read(os.path.join(result_dir, f"{f}.txt"), "result") for f in frame_ids]
    return kitti_eval(gt, dt, classes, protocol, **protocol_options)
