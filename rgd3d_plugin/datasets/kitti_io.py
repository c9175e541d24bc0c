"""Readers and writers for the KITTI-style files of VoD and TJ4DRadSet, with errors that name the file.

Every reader raises ValueError (or FileNotFoundError) naming the file, the line where there is
one, and what is wrong, so that a bad frame in a large dataset is found at once.
"""
import math
import os
import struct
from typing import Dict, List, Sequence, Tuple

import numpy as np

from ..runtime.atomic_write import atomic_write

# KITTI label columns after the class name (docs: the KITTI object devkit's readme).
LABEL_FIELDS = ("truncated", "occluded", "alpha", "bbox_x1", "bbox_y1", "bbox_x2", "bbox_y2",
                "height", "width", "length", "x", "y", "z", "rotation_y", "score")
_CALIB_SIZES = {"P2": 12, "R0_rect": 9, "Tr_velo_to_cam": 12}


def read_points(path: str, num_features: int) -> np.ndarray:
    """Reads a float32 point file.

    Args:
        path: the .bin file (float32, row-major).
        num_features: the number of float32 columns per point.

    Returns:
        [N, num_features] float32.

    Raises:
        ValueError: when the file size is not a multiple of 4 * num_features bytes (a truncated
            file, or a file with another number of columns).
    """
    if not os.path.isfile(path):
        raise FileNotFoundError(f"point file not found: {path}")
    size = os.path.getsize(path)
    row = 4 * num_features
    if size % row:
        raise ValueError(f"{path}: {size} bytes is not a multiple of {row} bytes "
                         f"({num_features} float32 columns per point): the file is truncated "
                         f"or has another number of columns")
    return np.fromfile(path, dtype=np.float32).reshape(-1, num_features)


def write_points(path: str, points: np.ndarray) -> None:
    """Writes [N, C] points as float32 rows (the layout `read_points` reads)."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    np.ascontiguousarray(points, dtype=np.float32).tofile(path)


def read_calib(path: str, required: Sequence[str] = ("P2", "Tr_velo_to_cam")) -> Dict[str, np.ndarray]:
    """Reads a KITTI calibration file by key name (not by line position).

    Lines are `KEY: v1 v2 ...`. P2 and Tr_velo_to_cam (radar -> camera in VoD's radar calib and in
    TJ4DRadSet) are 3x4, R0_rect is 3x3; all are returned as 4x4 float64. An absent R0_rect is
    the identity (TJ4DRadSet ships one, but other copies may not). Keys other than these are ignored.

    Args:
        path: the calib .txt file.
        required: keys that must be present.

    Returns:
        dict with 4x4 float64 `P2`, `R0_rect`, `Tr_velo_to_cam`.
    """
    if not os.path.isfile(path):
        raise FileNotFoundError(f"calibration file not found: {path}")
    found = {}
    with open(path) as f:
        for lineno, line in enumerate(f, 1):
            key, sep, values = line.partition(":")
            key = key.strip()
            if not sep or key not in _CALIB_SIZES:
                continue
            try:
                numbers = [float(v) for v in values.split()]
            except ValueError as e:
                raise ValueError(f"{path}:{lineno}: {key} has a value that is not a number ({e})") from None
            if not all(math.isfinite(v) for v in numbers):
                raise ValueError(f"{path}:{lineno}: {key} has a NaN or Inf value")
            if len(numbers) != _CALIB_SIZES[key]:
                raise ValueError(f"{path}:{lineno}: {key} needs {_CALIB_SIZES[key]} numbers, "
                                 f"got {len(numbers)}")
            found[key] = np.asarray(numbers, dtype=np.float64)
    missing = [k for k in required if k not in found]
    if missing:
        raise ValueError(f"{path}: calibration matrix {', '.join(missing)} missing "
                         f"(found: {', '.join(sorted(found)) or 'none'})")
    calib = {}
    for key in _CALIB_SIZES:
        mat = np.eye(4)
        if key in found:
            cols = _CALIB_SIZES[key] // 3
            mat[:3, :cols] = found[key].reshape(3, cols)
        calib[key] = mat
    return calib


def empty_annos() -> Dict[str, np.ndarray]:
    """The annos dict of a frame without label lines."""
    return dict(name=np.zeros(0, dtype=str), truncated=np.zeros(0), occluded=np.zeros(0, dtype=np.int64),
                alpha=np.zeros(0), bbox=np.zeros((0, 4)), dimensions=np.zeros((0, 3)),
                location=np.zeros((0, 3)), rotation_y=np.zeros(0), score=np.zeros(0))


def read_label(path: str, detections: bool = False) -> Dict[str, np.ndarray]:
    """Reads a KITTI label file, keeping every line (DontCare and all classes).

    Args:
        path: the label_2 .txt file; each line `type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry
            [score]`, camera frame, (x, y, z) the bottom centre.
        detections: the file holds detections (a result file): a negative size is an error (in a label
            file it is KITTI's placeholder of DontCare lines).

    Returns:
        dict of numpy arrays: name [M] str, truncated [M], occluded [M] int64, alpha [M], bbox [M, 4],
        dimensions [M, 3] as (l, h, w), location [M, 3], rotation_y [M], score [M] (0 when absent).
    """
    if not os.path.isfile(path):
        raise FileNotFoundError(f"label file not found: {path}")
    names: List[str] = []
    rows: List[List[float]] = []
    with open(path, "rb") as f:
        for lineno, raw in enumerate(f, 1):
            try:
                fields = raw.decode("utf-8").split()
            except UnicodeDecodeError as err:
                raise ValueError(f"{path}:{lineno}: not a line of text (byte 0x{raw[err.start]:02x} at column "
                                 f"{err.start + 1}): a KITTI label file is text") from None
            if not fields:
                continue
            if len(fields) not in (15, 16):
                raise ValueError(f"{path}:{lineno}: a KITTI label line has 15 or 16 fields "
                                 f"(type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry [score]), "
                                 f"got {len(fields)}")
            values = []
            for name, text in zip(LABEL_FIELDS, fields[1:]):
                try:
                    values.append(float(text))
                except ValueError:
                    raise ValueError(f"{path}:{lineno}: field '{name}' is not a number: '{text}'") from None
                if not math.isfinite(values[-1]):
                    raise ValueError(f"{path}:{lineno}: field '{name}' is not finite: '{text}'")
                if detections and name in ("height", "width", "length") and values[-1] < 0:
                    raise ValueError(f"{path}:{lineno}: a detection's {name} is negative: '{text}'")
            names.append(fields[0])
            rows.append(values + [0.0] * (15 - len(values)))
    if not rows:
        return empty_annos()
    v = np.asarray(rows, dtype=np.float64)
    return dict(name=np.array(names, dtype=str), truncated=v[:, 0], occluded=v[:, 1].astype(np.int64),
                alpha=v[:, 2], bbox=v[:, 3:7], dimensions=v[:, [9, 7, 8]], location=v[:, 10:13],
                rotation_y=v[:, 13], score=v[:, 14])


def format_kitti_lines(anno: Dict[str, np.ndarray]) -> str:
    """KITTI label text of one frame: `type trunc occ alpha x1 y1 x2 y2 h w l x y z ry score` per line.

    Floats are written with `repr`, so reading the file back gives the same numbers.

    Args:
        anno: one frame's result dict (see `kitti_eval`); `dimensions` are (l, h, w).
    """
    n = len(anno["name"])
    dims = np.asarray(anno["dimensions"], dtype=np.float64).reshape(n, 3)
    cols = [np.asarray(anno.get("truncated", np.zeros(n)), dtype=np.float64).reshape(n, 1),
            np.asarray(anno.get("occluded", np.zeros(n)), dtype=np.float64).reshape(n, 1),
            np.asarray(anno.get("alpha", np.zeros(n)), dtype=np.float64).reshape(n, 1),
            np.asarray(anno["bbox"], dtype=np.float64).reshape(n, 4), dims[:, [1, 2, 0]],
            np.asarray(anno["location"], dtype=np.float64).reshape(n, 3),
            np.asarray(anno["rotation_y"], dtype=np.float64).reshape(n, 1),
            np.asarray(anno["score"], dtype=np.float64).reshape(n, 1)]
    table = np.concatenate(cols, axis=1)
    lines = []
    for name, row in zip(anno["name"], table.tolist()):
        row[1] = int(row[1])  # occlusion is an integer level
        lines.append(" ".join([str(name)] + [repr(v) for v in row]))
    return "".join(line + "\n" for line in lines)


def write_kitti_result(path: str, anno: Dict[str, np.ndarray]) -> None:
    """Writes one frame's label / result file atomically (`runtime.atomic_write`): an interrupted run never
    leaves a half-written `<frame>.txt`, and `read_label` reads the same numbers back."""
    atomic_write(path, format_kitti_lines(anno))


def read_image_shape(path: str) -> Tuple[int, int]:
    """(H, W) of a PNG or JPEG image, read from its header (no image library).

    Args:
        path: a .png or .jpg/.jpeg file.

    Returns:
        (height, width) in pixels.
    """
    with open(path, "rb") as f:
        head = f.read(24)
        if head[:8] == b"\x89PNG\r\n\x1a\n":
            if len(head) < 24 or head[12:16] != b"IHDR":
                raise ValueError(f"{path}: PNG without an IHDR header chunk")
            width, height = struct.unpack(">II", head[16:24])
            return int(height), int(width)
        if head[:2] == b"\xff\xd8":
            return _jpeg_shape(f, path)
    raise ValueError(f"{path}: not a PNG or JPEG file (unknown header {head[:4]!r})")


def _jpeg_shape(f, path: str) -> Tuple[int, int]:
    """Walks the JPEG marker segments up to the first start-of-frame (SOFn) segment."""
    f.seek(2)
    while True:
        byte = f.read(1)
        while byte == b"\xff":  # fill bytes before a marker
            byte = f.read(1)
        if not byte:
            raise ValueError(f"{path}: JPEG ends before a start-of-frame segment")
        marker = byte[0]
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:  # markers without a length
            continue
        length_bytes = f.read(2)
        if len(length_bytes) < 2:
            raise ValueError(f"{path}: JPEG truncated inside a segment header")
        length = struct.unpack(">H", length_bytes)[0]
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            sof = f.read(5)
            if len(sof) < 5:
                raise ValueError(f"{path}: JPEG truncated inside the start-of-frame segment")
            height, width = struct.unpack(">HH", sof[1:5])
            return int(height), int(width)
        f.seek(length - 2, os.SEEK_CUR)


def read_split(path: str) -> List[str]:
    """Frame ids of an ImageSets split file, one per line, as written (e.g. '00549')."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f"split file not found: {path}")
    with open(path) as f:
        return [line.strip() for line in f if line.strip()]
