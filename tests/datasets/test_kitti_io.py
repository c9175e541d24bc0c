"""KITTI file readers: values against the raw text, image headers, and the errors on bad files."""
import struct

import numpy as np
import pytest

from rgd3d_plugin.datasets.kitti_io import read_calib, read_image_shape, read_label, read_points, write_points

TJ4D_CALIB = """P0: 0 0 0 0 0 0 0 0 0 0 0 0
P2: 1.11042e+03 0 6.25197e+02 0 0 1.11032e+03 4.62072e+02 0 0 0 1 0
Tr_velo_to_cam: 0.01 -0.99 -0.007 0.003 -0.05 0.006 -0.99 1.33 0.99 0.01 -0.05 2.87
"""


def test_read_points_round_trip_and_size_errors(tmp_path):
    points = np.arange(35, dtype=np.float32).reshape(5, 7)
    path = tmp_path / "p.bin"
    write_points(str(path), points)
    np.testing.assert_array_equal(read_points(str(path), 7), points)
    with pytest.raises(ValueError, match=r"p\.bin: 140 bytes is not a multiple of 32 bytes \(8 float32 columns"):
        read_points(str(path), 8)  # a VoD file read with TJ4D's column count
    path.write_bytes(path.read_bytes()[:-6])  # truncated mid-point
    with pytest.raises(ValueError, match=r"p\.bin: 134 bytes .* truncated"):
        read_points(str(path), 7)
    with pytest.raises(FileNotFoundError, match="point file not found: .*missing.bin"):
        read_points(str(tmp_path / "missing.bin"), 7)
    (tmp_path / "empty.bin").write_bytes(b"")
    assert read_points(str(tmp_path / "empty.bin"), 7).shape == (0, 7)


def test_read_calib_by_key_with_identity_rect(tmp_path):
    path = tmp_path / "c.txt"
    path.write_text(TJ4D_CALIB)  # no R0_rect line, keys not in the usual positions
    calib = read_calib(str(path))
    np.testing.assert_array_equal(calib["R0_rect"], np.eye(4))
    np.testing.assert_allclose(calib["P2"][:3], [[1110.42, 0, 625.197, 0], [0, 1110.32, 462.072, 0], [0, 0, 1, 0]])
    np.testing.assert_array_equal(calib["P2"][3], [0, 0, 0, 1])
    assert calib["Tr_velo_to_cam"][1, 3] == pytest.approx(1.33)


def test_read_calib_real_vod_file(vod_example):
    path = vod_example / "radar" / "training" / "calib" / "00549.txt"
    calib = read_calib(str(path))
    lines = {k: v for k, _, v in (line.partition(":") for line in path.read_text().splitlines())}
    np.testing.assert_array_equal(calib["P2"][:3].ravel(), [float(v) for v in lines["P2"].split()])
    np.testing.assert_array_equal(calib["Tr_velo_to_cam"][:3].ravel(),
                                  [float(v) for v in lines["Tr_velo_to_cam"].split()])
    # in VoD's radar calib the camera projection lines P0..P3 are identical: P2 is the authors' P0
    np.testing.assert_array_equal(lines["P0"].split(), lines["P2"].split())


@pytest.mark.parametrize("text, message", [
    (TJ4D_CALIB.replace("P2:", "P5:"), r"c\.txt: calibration matrix P2 missing"),
    (TJ4D_CALIB.replace("Tr_velo_to_cam", "Tr_radar"), r"c\.txt: calibration matrix Tr_velo_to_cam missing"),
    (TJ4D_CALIB.replace(" 2.87", ""), r"c\.txt:3: Tr_velo_to_cam needs 12 numbers, got 11"),
    (TJ4D_CALIB.replace("1.11042e+03", "abc"), r"c\.txt:2: P2 has a value that is not a number"),
    (TJ4D_CALIB + "R0_rect: 1 0 0 0 1 0 0 0\n", r"c\.txt:4: R0_rect needs 9 numbers, got 8"),
    (TJ4D_CALIB.replace("0.003", "nan"), r"c\.txt:3: Tr_velo_to_cam has a NaN or Inf value"),
])
def test_read_calib_errors(tmp_path, text, message):
    path = tmp_path / "c.txt"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_calib(str(path))


def test_read_label_fields_against_raw_text(vod_example):
    path = vod_example / "radar" / "training" / "label_2" / "00549.txt"
    annos = read_label(str(path))
    rows = [line.split() for line in path.read_text().splitlines() if line.strip()]
    assert list(annos["name"]) == [r[0] for r in rows]
    for i, r in enumerate(rows):
        v = [float(x) for x in r[1:]]
        assert annos["truncated"][i] == v[0] and annos["occluded"][i] == int(v[1]) and annos["alpha"][i] == v[2]
        np.testing.assert_array_equal(annos["bbox"][i], v[3:7])
        np.testing.assert_array_equal(annos["dimensions"][i], [v[9], v[7], v[8]])  # (h, w, l) -> (l, h, w)
        np.testing.assert_array_equal(annos["location"][i], v[10:13])
        assert annos["rotation_y"][i] == v[13] and annos["score"][i] == v[14]


def test_read_label_empty_dontcare_and_errors(tmp_path):
    path = tmp_path / "l.txt"
    path.write_text("")
    annos = read_label(str(path))
    assert annos["bbox"].shape == (0, 4) and annos["name"].shape == (0,)
    path.write_text("DontCare -1 -1 -10 1 2 3 4 -1 -1 -1 -1000 -1000 -1000 -10\n"
                    "Truck 0 0 0 1 2 3 4 3 2.5 10 1 1.5 30 0.1\n")
    annos = read_label(str(path))
    assert list(annos["name"]) == ["DontCare", "Truck"] and annos["score"].tolist() == [0.0, 0.0]
    np.testing.assert_array_equal(annos["dimensions"][1], [10, 3, 2.5])
    path.write_text("Car 0 0 0 1 2 3 4 1 2 3 4 5 6 0\nCar 0 0 0 1 2 3 4 1 2 3 4 5\n")
    with pytest.raises(ValueError, match=r"l\.txt:2: a KITTI label line has 15 or 16 fields .* got 13"):
        read_label(str(path))
    path.write_text("Car 0 0 0 1 2 3 4 1 2 3 4 5 6 0\n\nCar 0 0 x 1 2 3 4 1 2 3 4 5 6 0\n")
    with pytest.raises(ValueError, match=r"l\.txt:3: field 'alpha' is not a number: 'x'"):
        read_label(str(path))
    path.write_text("Car 0 0 0 1 2 3 4 1 2 3 inf 5 6 0\n")
    with pytest.raises(ValueError, match=r"l\.txt:1: field 'x' is not finite: 'inf'"):
        read_label(str(path))


def test_image_shape_from_headers(tmp_path, vod_example):
    # VoD's camera images are 1936 x 1216 (the VoD documentation's camera resolution)
    assert read_image_shape(str(vod_example / "radar" / "training" / "image_2" / "00549.jpg")) == (1216, 1936)
    png = tmp_path / "a.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + struct.pack(">II", 640, 480)
                    + b"\x08\x02\x00\x00\x00")
    assert read_image_shape(str(png)) == (480, 640)
    # A JPEG with an APP1 segment and a DHT (0xC4, not a frame header) before the baseline SOF0
    jpg = tmp_path / "a.jpg"
    app1 = b"\xff\xe1" + struct.pack(">H", 10) + b"Exif\x00\x00\x00\x00"
    dht = b"\xff\xc4" + struct.pack(">H", 4) + b"\x00\x00"
    sof = b"\xff\xc0" + struct.pack(">HBHHB", 11, 8, 123, 456, 3) + b"\x00" * 3
    jpg.write_bytes(b"\xff\xd8" + app1 + dht + sof)
    assert read_image_shape(str(jpg)) == (123, 456)
    jpg.write_bytes(b"\xff\xd8" + app1)
    with pytest.raises(ValueError, match=r"a\.jpg: JPEG ends before a start-of-frame segment"):
        read_image_shape(str(jpg))
    (tmp_path / "b.png").write_bytes(b"GIF89a" + b"\x00" * 20)
    with pytest.raises(ValueError, match=r"b\.png: not a PNG or JPEG file"):
        read_image_shape(str(tmp_path / "b.png"))
