"""The PCD reader against files written here from the format's definition (ASCII and binary), and its errors."""
import numpy as np
import pytest

from rgd3d_plugin.apis.pcd import read_pcd, select_fields

FIELDS = ("x", "y", "z", "intensity", "ring")


def _header(fields, sizes, types, counts, n, data):
    return (f"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {' '.join(fields)}\n"
            f"SIZE {' '.join(map(str, sizes))}\nTYPE {' '.join(types)}\nCOUNT {' '.join(map(str, counts))}\n"
            f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n")


def _table(n, seed=0):
    rng = np.random.default_rng(seed)
    xyz = rng.uniform(-50, 50, (n, 3)).astype(np.float32)
    intensity = rng.normal(size=n)  # float64 in the file
    ring = rng.integers(0, 64, n).astype(np.uint16)
    return xyz, intensity, ring


def write_ascii(path, n, seed=0):
    xyz, intensity, ring = _table(n, seed)
    lines = [f"{a!r} {b!r} {c!r} {d!r} {e}" for (a, b, c), d, e in
             zip(xyz.astype(np.float64).tolist(), intensity.tolist(), ring.tolist())]
    path.write_text(_header(FIELDS, (4, 4, 4, 8, 2), "FFFFU", (1,) * 5, n, "ascii") + "\n".join(lines) + "\n")
    return xyz, intensity, ring


def write_binary(path, n, seed=0):
    xyz, intensity, ring = _table(n, seed)
    rows = np.zeros(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f8"), ("ring", "<u2")])
    rows["x"], rows["y"], rows["z"], rows["intensity"], rows["ring"] = xyz[:, 0], xyz[:, 1], xyz[:, 2], intensity, ring
    path.write_bytes(_header(FIELDS, (4, 4, 4, 8, 2), "FFFFU", (1,) * 5, n, "binary").encode() + rows.tobytes())
    return xyz, intensity, ring


@pytest.mark.parametrize("writer", [write_ascii, write_binary])
def test_fields_are_read_by_name_in_any_order(tmp_path, writer):
    path = tmp_path / "frame.pcd"
    xyz, intensity, ring = writer(path, 37)
    points = read_pcd(str(path))
    assert points.dtype.names == FIELDS and len(points) == 37
    got = select_fields(str(path), points, ["ring", "x", "y", "z", "intensity"])
    assert got.dtype == np.float32 and got.shape == (37, 5)
    np.testing.assert_array_equal(got[:, 0], ring.astype(np.float32))
    np.testing.assert_array_equal(got[:, 1:4], xyz)
    np.testing.assert_array_equal(got[:, 4], intensity.astype(np.float32))


def test_ascii_nan_values_are_kept_for_the_loader_to_drop(tmp_path):
    path = tmp_path / "nan.pcd"
    path.write_text(_header(("x", "y", "z"), (4, 4, 4), "FFF", (1, 1, 1), 2, "ascii") + "1 2 3\nnan 5 6\n")
    got = select_fields(str(path), read_pcd(str(path)), ["x", "y", "z"])
    assert got[0].tolist() == [1, 2, 3] and np.isnan(got[1, 0]) and got[1, 1:].tolist() == [5, 6]


def test_a_multi_valued_field_is_read_and_skipped(tmp_path):
    rows = np.zeros(3, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("normal", "<f4", (3,))])
    rows["x"] = [1, 2, 3]
    rows["normal"] = 7
    path = tmp_path / "normals.pcd"
    path.write_bytes(_header(("x", "y", "z", "normal"), (4, 4, 4, 4), "FFFF", (1, 1, 1, 3), 3, "binary").encode()
                     + rows.tobytes())
    points = read_pcd(str(path))
    assert select_fields(str(path), points, ["x", "y", "z"])[:, 0].tolist() == [1, 2, 3]
    with pytest.raises(ValueError, match=r"normals\.pcd: PCD field 'normal' holds several values per point"):
        select_fields(str(path), points, ["x", "normal"])


def test_a_missing_field_is_named_with_the_fields_present(tmp_path):
    path = tmp_path / "frame.pcd"
    write_ascii(path, 4)
    with pytest.raises(ValueError, match=r"frame\.pcd: PCD fields 'RCS', 'v_r' missing "
                                         r"\(the file has: x, y, z, intensity, ring\)"):
        select_fields(str(path), read_pcd(str(path)), ["x", "y", "z", "RCS", "v_r"])


@pytest.mark.parametrize("body, message", [
    (_header(("x", "y", "z"), (4, 4, 4), "FFF", (1, 1, 1), 2, "binary_compressed"),
     r"binary_compressed' is not supported; convert the file"),
    (_header(("x", "y", "z"), (4, 4, 4), "FFF", (1, 1, 1), 2, "binary") + "abc",
     r"binary PCD data holds 3 bytes, but 2 points of 12 bytes need 24: the file is truncated"),
    (_header(("x", "y", "z"), (4, 4, 4), "FFF", (1, 1, 1), 3, "ascii") + "1 2 3\n4 5 6\n",
     r"ascii PCD data has 2 rows, but the header says 3 points"),
    (_header(("x", "y", "z"), (4, 4, 4), "FFF", (1, 1, 1), 1, "ascii") + "1 2\n",
     r"ascii PCD point 0 has 2 values, but the fields need 3"),
    (_header(("x", "y", "z"), (4, 4, 4), "FFF", (1, 1, 1), 1, "ascii") + "1 2 a\n",
     r"ascii PCD data holds a value that is not a number"),
    (_header(("x", "y", "z"), (4, 4, 3), "FFF", (1, 1, 1), 1, "ascii") + "1 2 3\n",
     r"field 'z' has TYPE F with SIZE 3, which PCD does not define"),
    (_header(("x", "y"), (4, 4, 4), "FFF", (1, 1, 1), 1, "ascii") + "1 2 3\n",
     r"FIELDS, SIZE, TYPE and COUNT have different lengths \(2, 3, 3, 3\)"),
    (_header(("x", "x", "z"), (4, 4, 4), "FFF", (1, 1, 1), 1, "ascii") + "1 2 3\n",
     r"FIELDS names a field twice"),
    ("VERSION 0.7\nFIELDS x y z\n", r"PCD header ends before its DATA line"),
    ("ply\nformat ascii 1.0\n", r":1: not a PCD header line \(unknown key 'ply'\)"),
    (_header(("x", "y", "z"), (4, 4, 4), "FFF", (1, 1, 1), 2, "ascii").replace("POINTS 2", "POINTS 3"),
     r"PCD header says POINTS 3 but WIDTH x HEIGHT = 2"),
])
def test_malformed_files_name_the_file_and_the_problem(tmp_path, body, message):
    _assert_refused(tmp_path, body, r"bad\.pcd.*" + message)


_XYZ = _header(("x", "y", "z"), (4, 4, 4), "FFF", (1, 1, 1), 1, "binary")


@pytest.mark.parametrize("body, message", [
    # numpy alone would refuse these with its own words ("dtype size in bytes must fit into a C int", ...).
    (_XYZ.replace("COUNT 1 1 1", "COUNT 1 1 1000000000000"),
     r"one point 4000000000008 bytes or more \(field 'z' has COUNT 1000000000000\); at most 1048576"),
    (_XYZ.replace("COUNT 1 1 1", "COUNT 1 1 300000"), r"one point 1200008 bytes or more"),
    (_XYZ.replace("COUNT 1 1 1", "COUNT 1 1 0"), r"field 'z' has SIZE '4' and COUNT '0': both must be positive"),
    (_XYZ.replace("COUNT 1 1 1", "COUNT 1 1 -2"), r"field 'z' has SIZE '4' and COUNT '-2'"),
    (_XYZ.replace("SIZE 4 4 4", "SIZE 4 4 4.5"), r"field 'z' has SIZE '4.5' and COUNT '1'"),
    (_XYZ.replace("SIZE 4 4 4", "SIZE 4 4 99999999999999999999"), r"field 'z' has TYPE F with SIZE 9+"),
    (_XYZ.replace("TYPE F F F", "TYPE F F Q"), r"field 'z' has TYPE Q with SIZE 4, which PCD does not define"),
    (_XYZ.replace("FIELDS x y z", "FIELDS").replace("SIZE 4 4 4", "SIZE").replace("TYPE F F F", "TYPE")
     .replace("COUNT 1 1 1", "COUNT"), r"FIELDS names no field"),
    (_XYZ.replace("WIDTH 1", "WIDTH -1"), r"PCD header WIDTH must be one non-negative integer, got \['-1'\]"),
    (_XYZ.replace("HEIGHT 1", "HEIGHT 1 2"), r"PCD header HEIGHT must be one non-negative integer"),
    (_XYZ.replace("WIDTH 1\n", ""), r"PCD header WIDTH must be one non-negative integer, got None"),
    (_XYZ.replace("TYPE F F F\n", ""), r"PCD header has no TYPE line"),
    (_XYZ.replace("DATA binary", "DATA"), r"PCD DATA must be 'ascii' or 'binary', got ''"),
    (_XYZ.replace("WIDTH 1", "WIDTH 1000000000000").replace("POINTS 1", "POINTS 1000000000000"),
     r"binary PCD data holds 0 bytes, but 1000000000000 points of 12 bytes need 12000000000000"),
])
def test_every_malformed_header_names_the_file(tmp_path, body, message):
    _assert_refused(tmp_path, body, r"bad\.pcd: .*" + message)


def _assert_refused(tmp_path, body: str, pattern: str) -> None:
    """Writes `body` as bad.pcd and asserts that reading it raises a ValueError matching `pattern`."""
    path = tmp_path / "bad.pcd"
    path.write_text(body)
    with pytest.raises(ValueError, match=pattern):
        read_pcd(str(path))


def test_a_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"point file not found: .*nope\.pcd"):
        read_pcd(str(tmp_path / "nope.pcd"))
