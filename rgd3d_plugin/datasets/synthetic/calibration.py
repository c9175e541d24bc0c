"""The calibration every synthetic frame carries: a given file's text (the caller passes the real sample
file, so the frames hold byte copies of it), else the same numbers, typed below, in its line layout.
"""
import os
from typing import Dict, Optional, Tuple, Union

import numpy as np

from ..kitti_io import read_calib
from .profiles import DatasetProfile

# The values of ../shared/data/vod_example/radar/training/calib/00549.txt (identical in all 3 frames).
_VOD_P = [1495.468642, 0.0, 961.272442, 0.0, 0.0, 1495.468642, 624.89592, 0.0, 0.0, 0.0, 1.0, 0.0]
_VOD_TR = [-0.013857, -0.9997468, 0.01772762, 0.05283124, 0.10934269, -0.01913807, -0.99381983, 0.98100483,
           0.99390751, -0.01183297, 0.1095802, 1.44445002]
# The values of ../shared/data/tj4d_sample/training/calib/070070.txt (identical in all 41 frames).
_TJ4D_P = [1110.42, 0.0, 625.197, 0.0, 0.0, 1110.32, 462.072, 0.0, 0.0, 0.0, 1.0, 0.0]
_TJ4D_TR = [0.01307991, -0.9998881, -0.00723589, 0.00368563, -0.0598935, 0.00644008, -0.998184, 1.3341627,
            0.9981189, 0.01348954, -0.0598025, 2.8750224]
_IDENTITY = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
_ZEROS = [0.0] * 12

_FALLBACK = {
    "vod": [("P0", _VOD_P), ("P1", _VOD_P), ("P2", _VOD_P), ("P3", _VOD_P), ("R0_rect", _IDENTITY),
            ("Tr_velo_to_cam", _VOD_TR), ("Tr_imu_to_velo", [])],
    "tj4d": [("P0", _ZEROS), ("P1", _ZEROS), ("P2", _TJ4D_P), ("P3", _ZEROS), ("R0_rect", _IDENTITY),
             ("Tr_velo_to_cam", _TJ4D_TR), ("Tr_imu_to_cam", _TJ4D_TR)],
}


def fallback_calib_text(profile: DatasetProfile) -> str:
    """The typed calibration of `profile` in the KITTI calib line layout of the real file."""
    return "".join(f"{key}: {' '.join(repr(v) for v in values)}\n" for key, values in _FALLBACK[profile.name])


def _typed_matrices(profile: DatasetProfile) -> Dict[str, np.ndarray]:
    """The typed fallback as 4x4 float64 `P2`, `R0_rect`, `Tr_velo_to_cam` (read_calib's layout)."""
    values = dict(_FALLBACK[profile.name])
    calib = {}
    for key in ("P2", "R0_rect", "Tr_velo_to_cam"):
        mat = np.eye(4)
        cols = len(values[key]) // 3
        mat[:3, :cols] = np.reshape(values[key], (3, cols))
        calib[key] = mat
    return calib


def load_calibration(profile: DatasetProfile, calib_file: Optional[Union[str, os.PathLike]] = None
                     ) -> Tuple[bytes, Dict[str, np.ndarray]]:
    """The calibration file content to write and its matrices.

    Args:
        profile: the dataset profile (its typed values are used when no file is given).
        calib_file: a KITTI calibration file to copy into every frame, e.g. the real sample file
            `profile.calib_sample` under the shared data folder; None: the typed values of `profile`.

    Returns:
        (content, calib): the file's bytes (line endings included: TJ4D's are CRLF) and its matrices (read
        with `kitti_io.read_calib`), or the typed fallback's text and matrices.

    Raises:
        FileNotFoundError: if `calib_file` is given and does not exist.
        ValueError: if it lacks a matrix the frames need (`P2`, `Tr_velo_to_cam`), naming the file.
    """
    if calib_file is None:
        return fallback_calib_text(profile).encode(), _typed_matrices(profile)
    calib = read_calib(os.fspath(calib_file))
    with open(calib_file, "rb") as f:
        return f.read(), calib
