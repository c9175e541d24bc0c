"""Layout, file sizes, point columns and value ranges of the synthetic datasets."""
import collections
import math

import numpy as np
import pytest

from rgd3d_plugin.datasets.kitti_io import read_calib, read_image_shape
from rgd3d_plugin.datasets.synthetic import generate_dataset, get_profile
from rgd3d_plugin.datasets.synthetic.calibration import fallback_calib_text, load_calibration
from rgd3d_plugin.datasets.synthetic.images import grey_jpeg

FRAMES = 6


@pytest.fixture(scope="module")
def vod5(tmp_path_factory):
    root = tmp_path_factory.mktemp("vod5")
    generate_dataset("vod", root, FRAMES, seed=1, radar_scans=5)
    return root


@pytest.fixture(scope="module")
def tj4d(tmp_path_factory):
    root = tmp_path_factory.mktemp("tj4d")
    generate_dataset("tj4d", root, FRAMES, seed=1)
    return root


def _points(path, columns):
    size = path.stat().st_size
    assert size % (4 * columns) == 0, path
    return np.fromfile(path, dtype=np.float32).reshape(-1, columns).astype(np.float64)


def test_vod_layout_as_shipped(vod5):
    ids = [f"{i:05d}" for i in range(FRAMES)]
    for folder in ("radar", "radar_5_scans"):
        for kind, ext in (("velodyne", "bin"), ("calib", "txt"), ("label_2", "txt"), ("image_2", "jpg")):
            assert sorted(p.name for p in (vod5 / folder / "training" / kind).iterdir()) == [f"{i}.{ext}" for i in ids]
        sets = vod5 / folder / "ImageSets"
        assert sets.joinpath("train.txt").read_text().split() == ids[:5]  # 0.2 of 6 frames -> 1 val frame
        assert sets.joinpath("val.txt").read_text().split() == ids[5:]
        assert sets.joinpath("test.txt").read_text() == ""
    assert not (vod5 / "lidar").exists() and not (vod5 / "radar" / "training" / "pose").exists()


def test_tj4d_layout_as_shipped(tj4d):
    ids = [f"{i:06d}" for i in range(FRAMES)]
    for kind, ext in (("velodyne", "bin"), ("calib", "txt"), ("label_2", "txt")):
        assert sorted(p.name for p in (tj4d / "training" / kind).iterdir()) == [f"{i}.{ext}" for i in ids]
    assert not (tj4d / "training" / "image_2").exists()
    assert (tj4d / "ImageSets" / "train.txt").read_text().split() == ids[:5]
    assert (tj4d / "ImageSets" / "test.txt").read_text().split() == ids[5:]


def test_calibration_is_the_given_file(shared_data, tmp_path):
    real_vod = shared_data / "vod_example/radar/training/calib/00549.txt"
    real_tj4d = shared_data / "tj4d_sample/training/calib/070070.txt"
    generate_dataset("vod", tmp_path / "vod", 2, seed=1, radar_scans=5, calib_file=real_vod)
    generate_dataset("tj4d", tmp_path / "tj4d", 2, seed=1, calib_file=str(real_tj4d))
    assert (tmp_path / "vod/radar_5_scans/training/calib/00001.txt").read_bytes() == real_vod.read_bytes()
    assert (tmp_path / "tj4d/training/calib/000001.txt").read_bytes() == real_tj4d.read_bytes()


def test_calibration_defaults_to_the_typed_values_and_a_missing_file_is_named(vod5, tmp_path):
    typed = fallback_calib_text(get_profile("vod")).encode()
    assert (vod5 / "radar/training/calib/00003.txt").read_bytes() == typed
    with pytest.raises(FileNotFoundError, match=r"calibration file not found: .*absent\.txt"):
        generate_dataset("vod", tmp_path / "out", 1, seed=0, calib_file=tmp_path / "absent.txt")
    assert not (tmp_path / "out").exists()  # refused before anything is written


@pytest.mark.parametrize("fmt, sample", [("vod", "vod_example/radar/training/calib/00549.txt"),
                                         ("tj4d", "tj4d_sample/training/calib/070070.txt")])
def test_typed_fallback_calibration_equals_the_real_file(fmt, sample, shared_data, tmp_path):
    profile = get_profile(fmt)
    text, calib = load_calibration(profile)
    assert text == fallback_calib_text(profile).encode()
    (tmp_path / "calib.txt").write_bytes(text)
    real = read_calib(str(shared_data / sample))
    for key in ("P2", "R0_rect", "Tr_velo_to_cam"):
        np.testing.assert_array_equal(calib[key], real[key])
        np.testing.assert_array_equal(read_calib(str(tmp_path / "calib.txt"))[key], real[key])
    # same keys, in the same order, as the real file
    keys = [line.split(":")[0] for line in text.decode().splitlines()]
    assert keys == [line.split(":")[0] for line in (shared_data / sample).read_text().splitlines() if line.strip()]


def test_images_are_valid_jpegs_of_the_vod_size(vod5):
    path = vod5 / "radar/training/image_2/00000.jpg"
    assert read_image_shape(str(path)) == (1216, 1936)
    pil = pytest.importorskip("PIL.Image")
    with pil.open(path) as image:
        assert image.format == "JPEG" and image.size == (1936, 1216)
        assert set(np.unique(np.asarray(image))) == {128}


@pytest.mark.parametrize("height, width", [(1, 1), (9, 17), (16, 24)])
def test_jpeg_decodes_at_odd_sizes(height, width):
    pil = pytest.importorskip("PIL.Image")
    import io
    with pil.open(io.BytesIO(grey_jpeg(height, width))) as image:
        assert image.size == (width, height) and np.asarray(image).max() == 128 == np.asarray(image).min()


def test_jpeg_rejects_bad_sizes():
    with pytest.raises(ValueError, match="JPEG height and width"):
        grey_jpeg(0, 10)


def test_vod_columns_and_ranges(vod5):
    for i in range(FRAMES):
        single = _points(vod5 / f"radar/training/velodyne/{i:05d}.bin", 7)
        multi = _points(vod5 / f"radar_5_scans/training/velodyne/{i:05d}.bin", 7)
        # single scan: the real frames hold 242 to 352 points; the 5-scan cloud about 5x that
        assert 180 <= len(single) <= 450
        assert 3.5 <= len(multi) / len(single) <= 6.0
        assert set(np.unique(multi[:, 6])) == {0.0, -1.0, -2.0, -3.0, -4.0}
        assert not np.signbit(multi[multi[:, 6] == 0, 6]).any()  # +0.0 as in the real files, not -0.0
        np.testing.assert_array_equal(multi[multi[:, 6] == 0], single)  # radar/ is the current scan
        assert np.all(single[:, 6] == 0)
        assert np.all((multi[:, 3] > -80) & (multi[:, 3] < 50))  # RCS in dBsm
        assert np.all(np.abs(multi[:, 4]) < 30) and np.all(np.abs(multi[:, 5]) < 30)
        assert np.all(np.hypot(multi[:, 0], multi[:, 1]) <= 101.0) and np.all(single[:, 0] > 0.0)
        azimuth = np.degrees(np.arctan2(single[:, 1], single[:, 0]))
        assert np.all(np.abs(azimuth) <= 75.0 + 5 * 0.3)  # the radar's FOV + 5 sigma of noise
        # v_r_compensated - v_r = v_ego x / |p| for every current-scan point: one ego speed per frame
        ego = (single[:, 5] - single[:, 4]) / (single[:, 0] / np.linalg.norm(single[:, :3], axis=1))
        assert np.ptp(ego) < 1e-3 * max(1.0, abs(np.median(ego)))
        assert 0.0 <= np.median(ego) <= 5.5  # ego speed in [0, 5.5] m/s


def test_tj4d_columns_and_ranges(tj4d):
    for i in range(FRAMES):
        p = _points(tj4d / f"training/velodyne/{i:06d}.bin", 8)
        assert 2000 <= len(p) <= 3500  # the sample frames: 2,302 to 3,191
        rng = np.linalg.norm(p[:, :3], axis=1)
        np.testing.assert_allclose(p[:, 4], rng, rtol=1e-6)
        np.testing.assert_allclose(p[:, 6], -np.degrees(np.arctan2(p[:, 1], p[:, 0])), atol=1e-3)
        beta = -np.degrees(np.arcsin(p[:, 2] / rng))
        assert np.mean(np.abs(p[:, 7] - beta) < 1e-3) > 0.8
        assert np.all((p[:, 5] >= 0.5) & (p[:, 5] <= 25.0))
        assert np.all(rng <= 372.0) and np.all(np.abs(p[:, 6]) <= 60.0 + 5 * 0.5)  # FOV + 5 sigma of noise
        # V_r is not ego-compensated: static points read -v_ego x / |p|; most points are static
        speed = -p[:, 3] / (p[:, 0] / rng)
        assert np.mean(np.abs(speed - np.median(speed)) < 0.5) > 0.75
        assert -0.05 <= np.median(speed) <= 19.05  # ego speed in [0, 19] m/s, plus noise


def _label_fields(path):
    return [line.split() for line in path.read_text().splitlines()]


def test_label_lines_have_each_datasets_columns(vod5, tj4d):
    vod_names, tj4d_names = collections.Counter(), collections.Counter()
    for i in range(FRAMES):
        for fields in _label_fields(vod5 / f"radar/training/label_2/{i:05d}.txt"):
            assert len(fields) == 16 and fields[-1] == "1"
            vod_names[fields[0]] += 1
            if fields[0] == "DontCare":
                assert fields[1:4] == ["-1", "-1", "-10"] and fields[8:15] == ["-1"] * 3 + ["-1000"] * 3 + ["-10"]
            else:
                assert fields[1] in ("0", "1") and fields[2] in ("0", "1", "2")
        for fields in _label_fields(tj4d / f"training/label_2/{i:06d}.txt"):
            assert len(fields) == 15 and fields[3] == "0.0"
            tj4d_names[fields[0]] += 1
    assert {"Car", "Pedestrian", "Cyclist", "rider", "bicycle"} <= set(vod_names)
    assert set(vod_names) <= {"Car", "Pedestrian", "Cyclist", "rider", "bicycle", "moped_scooter", "DontCare"}
    assert vod_names["rider"] == vod_names["Cyclist"]
    assert set(tj4d_names) <= {"Car", "Pedestrian", "Cyclist", "Truck"} and tj4d_names["Car"] > 0
    assert (vod5 / "radar/training/label_2/00001.txt").read_bytes() == \
        (vod5 / "radar_5_scans/training/label_2/00001.txt").read_bytes()


def test_alpha_is_the_observation_angle_in_vod(vod5):
    for i in range(FRAMES):
        for f in _label_fields(vod5 / f"radar/training/label_2/{i:05d}.txt"):
            if f[0] != "DontCare":
                x, z, ry = float(f[11]), float(f[13]), float(f[14])
                expected = ry - math.atan2(x, z)
                assert abs((float(f[3]) - expected + math.pi) % (2 * math.pi) - math.pi) < 1e-9
