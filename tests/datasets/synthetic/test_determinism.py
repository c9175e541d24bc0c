"""The synthetic generator is deterministic per seed, and frame i depends only on (seed, i)."""
import pathlib

import numpy as np

from rgd3d_plugin.datasets.synthetic import frame_rng, generate_dataset, generate_frame, get_profile
from rgd3d_plugin.datasets.synthetic.calibration import load_calibration


def _tree(root: pathlib.Path) -> dict:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_same_seed_same_bytes_other_seed_other_frames(tmp_path):
    for name in ("a", "b", "c"):
        generate_dataset("vod", tmp_path / name, 4, seed=7 if name != "c" else 8, radar_scans=5)
    a, b, c = (_tree(tmp_path / n) for n in "abc")
    assert len(a) == 2 * 4 * 4 + 2 * 3  # 2 folders x 4 frames x (bin, calib, label, jpg) + 2 x 3 splits
    assert a == b
    assert a.keys() == c.keys()
    for key in a:
        if "velodyne" in key or "label_2" in key:
            assert a[key] != c[key], key


def test_frame_does_not_depend_on_the_number_of_frames(tmp_path):
    generate_dataset("tj4d", tmp_path / "two", 2, seed=3)
    generate_dataset("tj4d", tmp_path / "five", 5, seed=3)
    for kind in ("velodyne/000001.bin", "label_2/000001.txt"):
        assert (tmp_path / "two/training" / kind).read_bytes() == (tmp_path / "five/training" / kind).read_bytes()


def test_in_memory_frame_matches_written_frame(tmp_path):
    # The writer's frame 2 is generate_frame(frame_rng(seed, 2)): tests below rely on it.
    generate_dataset("vod", tmp_path, 3, seed=11, radar_scans=5)
    profile = get_profile("vod")
    _, calib = load_calibration(profile)
    frame = generate_frame(profile, calib, frame_rng(11, 2), num_scans=5)
    written = np.fromfile(tmp_path / "radar_5_scans/training/velodyne/00002.bin", dtype=np.float32).reshape(-1, 7)
    np.testing.assert_array_equal(written, frame.points)
