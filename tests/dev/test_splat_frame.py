"""dev/splat_frame.py: the picture of a splatted VoD frame (docs/ops.md) and the interim demo."""

import numpy as np
import pytest

from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT

_TOOL = load_script(REPO_ROOT / "dev" / "splat_frame.py")
VOD_RANGE, load_points, splat_points = _TOOL.VOD_RANGE, _TOOL.load_points, _TOOL.splat_points


def test_real_vod_frame_lands_where_its_points_are(vod_example):
    points = load_points(str(vod_example / "radar" / "training" / "velodyne" / "00549.bin"))
    assert points.shape == (322, 7)
    image = splat_points(points).numpy()
    assert image.shape == (320, 320, 3) and 0 <= image.min() and image.max() <= 1
    inside = (points[:, 0] > 1) & (points[:, 0] < 50) & (np.abs(points[:, 1]) < 24)
    cols = ((points[inside, 0] - VOD_RANGE[0]) / 0.16).astype(int)
    rows = ((points[inside, 1] - VOD_RANGE[1]) / 0.16).astype(int)
    assert (image[rows, cols].sum(1) > 0.05).all()  # every in-range point is visible at its pixel
    assert (image.sum(2) > 0).mean() < 0.5  # and the map is not filled everywhere


def test_wrongly_sized_point_file_names_the_file(tmp_path):
    bad = tmp_path / "broken.bin"
    np.zeros(10, dtype=np.float32).tofile(bad)
    with pytest.raises(ValueError, match=r"broken.bin: 10 float32 values is not a multiple of 7"):
        load_points(str(bad))
