"""A user's radar frame from a file or an array, as the raw [N, D] float32 columns the config loads.

D is the `load_dim` of the config's `LoadPointsFromFile` (VoD 7, TJ4DRadSet 8): the columns of the dataset's
own `.bin` files, before normalisation. Accepted: `.bin` (float32 rows of D columns), `.npy` (a numeric
[N, D] array), `.pcd` (ASCII or binary, fields picked by name), and numpy arrays or torch tensors [N, D].
"""
import os
from typing import Optional, Sequence

import numpy as np
import torch

from rgd3d_plugin.datasets.kitti_io import read_points
from rgd3d_plugin.registry import DATASETS

from .pcd import read_pcd, select_fields

POINT_EXTENSIONS = (".bin", ".npy", ".pcd")


def dataset_fact(dataset_type: Optional[str], name: str):
    """A registered dataset class's attribute (`POINT_FEATURES`, `IMAGE_SHAPE`, ...), or None for a dataset type
    that is not this plugin's or has no such fact."""
    dataset_cls = DATASETS.get(dataset_type) if dataset_type else None
    return getattr(dataset_cls, name, None) or None


def feature_names(dataset_type: Optional[str], load_dim: int) -> Sequence[str]:
    """The names of the D raw columns: the dataset's `POINT_FEATURES` (the PCD field names looked up by
    default; VoD, TJ4DRadSet) or x, y, z, feat3, feat4, ..."""
    names = dataset_fact(dataset_type, "POINT_FEATURES")
    if names is not None and len(names) == load_dim:
        return tuple(names)
    return ("x", "y", "z") + tuple(f"feat{i}" for i in range(3, load_dim))


def _check_columns(points: np.ndarray, load_dim: int, names: Sequence[str], where: str) -> np.ndarray:
    if points.ndim != 2 or points.shape[1] != load_dim:
        raise ValueError(f"{where}: points must have shape [N, {load_dim}] ({', '.join(names)}: the config's "
                         f"LoadPointsFromFile load_dim), got {list(points.shape)}")
    if not np.issubdtype(points.dtype, np.number) or np.issubdtype(points.dtype, np.complexfloating):
        raise ValueError(f"{where}: points must be real numbers, got dtype {points.dtype}")
    return np.ascontiguousarray(points, dtype=np.float32)


def points_from_array(points, load_dim: int, names: Sequence[str], where: str = "points") -> np.ndarray:
    """A numpy array or torch tensor [N, D] -> [N, D] float32 numpy (ValueError naming `where`)."""
    if isinstance(points, torch.Tensor):
        points = points.detach().cpu().numpy()
    if not isinstance(points, np.ndarray):
        raise TypeError(f"{where}: a frame must be a file path, a numpy array or a torch tensor, "
                        f"got {type(points).__name__}")
    return _check_columns(points, load_dim, names, where)


def read_point_file(path: str, load_dim: int, names: Sequence[str],
                    pcd_fields: Optional[Sequence[str]] = None) -> np.ndarray:
    """Reads one frame file into its raw [N, D] float32 columns.

    Args:
        path: a `.bin`, `.npy` or `.pcd` file.
        load_dim: D, the config's columns per point.
        names: the D column names (messages; the PCD fields looked up unless `pcd_fields` is given).
        pcd_fields: the PCD field names holding the D columns, in the config's order.

    Returns:
        [N, D] float32 (N = 0 for an empty file).

    Raises:
        FileNotFoundError: no such file.
        ValueError: an unknown extension, a size that is not a multiple of D float32 values, an array of
            another shape, a PCD without a needed field; each names the file.
    """
    ext = os.path.splitext(path)[1].lower()
    if ext not in POINT_EXTENSIONS:
        raise ValueError(f"{path}: unknown point file extension '{ext}'; expected one of "
                         f"{', '.join(POINT_EXTENSIONS)}")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"point file not found: {path}")
    if ext == ".bin":
        return read_points(path, load_dim)
    if ext == ".npy":
        try:
            array = np.load(path, allow_pickle=False)
        except ValueError as err:  # pickled object arrays, or not an .npy file at all
            raise ValueError(f"{path}: not a numeric .npy array ({err})") from None
        return _check_columns(array, load_dim, names, path)
    fields = list(pcd_fields) if pcd_fields is not None else list(names)
    if len(fields) != load_dim:
        raise ValueError(f"pcd_fields names {len(fields)} fields ({', '.join(fields)}), but the config's points "
                         f"have {load_dim} columns ({', '.join(names)})")
    return select_fields(path, read_pcd(path), fields)
