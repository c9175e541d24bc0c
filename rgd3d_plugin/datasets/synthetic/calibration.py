"""The calibration every synthetic frame carries: the real sample file's text, and its matrices.

The file is read from the shared data folder (`rgd3d_plugin.utils.shared_data`) at generation time (so
the files are byte copies of the real ones); where that folder is absent, the same numbers typed below
are written in the same line layout.
"""
import pathlib
from typing import Dict, Optional, Tuple

import numpy as np

from ...utils.shared_data import shared_data_dir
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


def load_calibration(profile: DatasetProfile, shared_data: Optional[pathlib.Path] = None
                     ) -> Tuple[bytes, Dict[str, np.ndarray]]:
    """The calibration file content to write and its matrices.

    Args:
        profile: the dataset profile (its `calib_sample` names the real file).
        shared_data: the real sample folder; default `shared_data_dir()` ($RGD3D_SHARED_DATA, else
            ../shared/data from the current directory).

    Returns:
        (content, calib): the real file's bytes (line endings included: TJ4D's are CRLF) and its
        matrices (read with `kitti_io.read_calib`) when it exists, else the typed fallback's.
    """
    path = pathlib.Path(shared_data or shared_data_dir()) / profile.calib_sample
    if path.is_file():
        return path.read_bytes(), read_calib(str(path))
    return fallback_calib_text(profile).encode(), _typed_matrices(profile)
