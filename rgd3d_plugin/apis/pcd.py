"""Reading PCD point files (PCL's format, versions 0.6 and 0.7) with `DATA ascii` or `DATA binary`.

A PCD file is a text header (`FIELDS`, `SIZE`, `TYPE`, `COUNT`, `WIDTH`, `HEIGHT`, `POINTS`, `DATA`) followed
by the points, one row per point: whitespace-separated numbers for `ascii`, packed little-endian values for
`binary`. Fields are selected by name, so the file's column order does not matter. `binary_compressed`
(LZF, column-major) is refused with a message saying how to convert the file.
"""
import os
from typing import Dict, List, Sequence

import numpy as np

_NUMPY_TYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("I", 1): "i1", ("I", 2): "<i2", ("I", 4): "<i4",
                ("I", 8): "<i8", ("U", 1): "u1", ("U", 2): "<u2", ("U", 4): "<u4", ("U", 8): "<u8"}
_HEADER_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA")
_MAX_HEADER_LINES = 64
# Bytes of one point row: PCL's widest point types (a feature histogram field, COUNT 308) need a few kB.
_MAX_ROW_BYTES = 1 << 20


def _parse_header(path: str, f) -> Dict[str, List[str]]:
    """Reads header lines up to and including DATA; the file is left at the first data byte."""
    header: Dict[str, List[str]] = {}
    for lineno in range(1, _MAX_HEADER_LINES + 1):
        raw = f.readline()
        if not raw:
            raise ValueError(f"{path}: PCD header ends before its DATA line")
        line = raw.decode("ascii", errors="replace").strip()
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        if key not in _HEADER_KEYS:
            raise ValueError(f"{path}:{lineno}: not a PCD header line (unknown key '{key}'); "
                             f"expected one of {', '.join(_HEADER_KEYS)}")
        header[key] = values
        if key == "DATA":
            return header
    raise ValueError(f"{path}: no DATA line in the first {_MAX_HEADER_LINES} lines: not a PCD file")


def _int_value(path: str, header: Dict[str, List[str]], key: str) -> int:
    values = header.get(key)
    if not values or len(values) != 1 or not values[0].isdigit():
        raise ValueError(f"{path}: PCD header {key} must be one non-negative integer, got {values}")
    return int(values[0])


def _row_dtype(path: str, header: Dict[str, List[str]]) -> np.dtype:
    """The numpy dtype of one point row (one named entry per field, sub-arrays for COUNT > 1)."""
    for key in ("FIELDS", "SIZE", "TYPE"):
        if key not in header:
            raise ValueError(f"{path}: PCD header has no {key} line")
    fields, sizes, types = header["FIELDS"], header["SIZE"], header["TYPE"]
    counts = header.get("COUNT", ["1"] * len(fields))
    if not len(fields) == len(sizes) == len(types) == len(counts):
        raise ValueError(f"{path}: PCD header FIELDS, SIZE, TYPE and COUNT have different lengths "
                         f"({len(fields)}, {len(sizes)}, {len(types)}, {len(counts)})")
    if not fields:
        raise ValueError(f"{path}: PCD header FIELDS names no field")
    if len(set(fields)) != len(fields):
        raise ValueError(f"{path}: PCD header FIELDS names a field twice: {fields}")
    entries, row_bytes = [], 0
    for name, size, kind, count in zip(fields, sizes, types, counts):
        if not size.isdigit() or not count.isdigit() or int(count) < 1:
            raise ValueError(f"{path}: field '{name}' has SIZE {size!r} and COUNT {count!r}: "
                             f"both must be positive integers")
        numpy_type = _NUMPY_TYPES.get((kind, int(size)))
        if numpy_type is None:
            raise ValueError(f"{path}: field '{name}' has TYPE {kind} with SIZE {size}, which PCD does not define")
        row_bytes += int(size) * int(count)
        if row_bytes > _MAX_ROW_BYTES:  # numpy's own limit is a C int; far below it no PCD file is sane
            raise ValueError(f"{path}: PCD header makes one point {row_bytes} bytes or more (field '{name}' has "
                             f"COUNT {count}); at most {_MAX_ROW_BYTES} bytes per point are read")
        entries.append((name, numpy_type) if int(count) == 1 else (name, numpy_type, (int(count),)))
    return np.dtype(entries)


def read_pcd(path: str) -> np.ndarray:
    """Reads every point of a PCD file.

    Args:
        path: a `.pcd` file with `DATA ascii` or `DATA binary`.

    Returns:
        A structured array [N] with one named entry per PCD field (the file's types; a field of
        COUNT > 1 is a sub-array).

    Raises:
        FileNotFoundError: the file does not exist.
        ValueError: a malformed header, a data section shorter or longer than the header says, a value
            that is not a number, or `DATA binary_compressed`; the message names the file.
    """
    if not os.path.isfile(path):
        raise FileNotFoundError(f"point file not found: {path}")
    with open(path, "rb") as f:
        header = _parse_header(path, f)
        data = f.read()
    dtype = _row_dtype(path, header)
    width, height = _int_value(path, header, "WIDTH"), _int_value(path, header, "HEIGHT")
    num_points = _int_value(path, header, "POINTS") if "POINTS" in header else width * height
    if num_points != width * height:
        raise ValueError(f"{path}: PCD header says POINTS {num_points} but WIDTH x HEIGHT = {width * height}")
    mode = header["DATA"][0].lower() if header["DATA"] else ""
    if mode == "binary":
        if len(data) < num_points * dtype.itemsize:
            raise ValueError(f"{path}: binary PCD data holds {len(data)} bytes, but {num_points} points of "
                             f"{dtype.itemsize} bytes need {num_points * dtype.itemsize}: the file is truncated")
        return np.frombuffer(data, dtype=dtype, count=num_points).copy()
    if mode == "ascii":
        return _parse_ascii(path, data, dtype, num_points)
    if mode == "binary_compressed":
        raise ValueError(f"{path}: PCD 'DATA binary_compressed' is not supported; convert the file to binary or "
                         f"ascii first (e.g. PCL's `pcl_convert_pcd_ascii_binary {os.path.basename(path)} out.pcd 1`)")
    raise ValueError(f"{path}: PCD DATA must be 'ascii' or 'binary', got {' '.join(header['DATA'])!r}")


def _parse_ascii(path: str, data: bytes, dtype: np.dtype, num_points: int) -> np.ndarray:
    rows = [line.split() for line in data.decode("ascii", errors="replace").splitlines() if line.strip()]
    columns = sum(int(np.prod(dtype[name].shape or (1,))) for name in dtype.names)
    if len(rows) != num_points:
        raise ValueError(f"{path}: ascii PCD data has {len(rows)} rows, but the header says {num_points} points")
    for i, row in enumerate(rows):
        if len(row) != columns:
            raise ValueError(f"{path}: ascii PCD point {i} has {len(row)} values, but the fields need {columns}")
    try:
        table = np.asarray(rows, dtype=np.float64).reshape(num_points, columns)
    except ValueError as err:
        raise ValueError(f"{path}: ascii PCD data holds a value that is not a number ({err})") from None
    out = np.zeros(num_points, dtype=dtype)
    start = 0
    for name in dtype.names:
        width = int(np.prod(dtype[name].shape or (1,)))
        out[name] = table[:, start:start + width].reshape(out[name].shape)
        start += width
    return out


def select_fields(path: str, points: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """Columns of a PCD structured array by field name.

    Args:
        path: the file (for messages).
        points: [N] structured array from `read_pcd`.
        names: the PCD field names to take, in order; each must be a scalar field (COUNT 1).

    Returns:
        [N, len(names)] float32.

    Raises:
        ValueError: naming the missing (or multi-valued) fields and the fields the file has.
    """
    missing = [n for n in names if n not in points.dtype.names]
    if missing:
        raise ValueError(f"{path}: PCD field{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))} "
                         f"missing (the file has: {', '.join(points.dtype.names)})")
    multi = [n for n in names if points.dtype[n].shape]
    if multi:
        raise ValueError(f"{path}: PCD field{'s' if len(multi) > 1 else ''} {', '.join(map(repr, multi))} "
                         f"hold{'' if len(multi) > 1 else 's'} several values per point (COUNT > 1); "
                         f"a point feature needs COUNT 1")
    if not names:
        return np.zeros((len(points), 0), dtype=np.float32)
    return np.stack([points[n].astype(np.float32) for n in names], axis=1)
