"""dev/synthetic_stats.py reproduces the figures ../shared/data/README.md states for the real frames."""
import re

import numpy as np

from rgd3d_plugin.datasets.kitti_io import read_split
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT


def _tool():
    return load_script(REPO_ROOT / "dev" / "synthetic_stats.py")


def _figures(cell: str):
    """The numbers of an object cell ("median; p10 to p90; near / far; share (count)"), in that order."""
    return [float(v) for v in re.findall(r"\d+(?:\.\d+)?", cell)]


def test_real_vod_figures_match_the_readme(vod_example):
    tool = _tool()
    root = vod_example / "radar"
    per_frame, in_range, share, objects, rows = tool.frame_stats(root / "training", "vod",
                                                                 read_split(str(root / "ImageSets" / "full.txt")))
    # README: 242 to 352 points (median 322), 187 to 207 in range, share 0.22
    assert (per_frame.min(), int(np.median(per_frame)), per_frame.max()) == (242, 322, 352)
    assert (in_range.min(), in_range.max()) == (187, 207) and round(share, 2) == 0.22
    # README: points per Pedestrian 2; 0 to 5; 4 / 0; 0.31 (16)
    assert tool.object_cell(objects, "Pedestrian") == "2; 0 to 5; 4 / 0; 0.31 (16)"
    np.testing.assert_allclose(np.percentile(rows[:, 0], [5, 50, 95]), [-42, -14, 3], atol=0.5)  # RCS


def test_real_tj4d_figures_match_the_readme(tj4d_sample):
    tool = _tool()
    per_frame, _, share, objects, _ = tool.frame_stats(tj4d_sample / "training", "tj4d",
                                                       read_split(str(tj4d_sample / "ImageSets" / "full.txt")))
    # README: 2,302 to 3,191 points (median 2,567), share 0.02, Car 4; 0 to 11; 8 / 2; 0.25 (152)
    assert (per_frame.min(), int(np.median(per_frame)), per_frame.max()) == (2302, 2567, 3191)
    assert round(share, 2) == 0.02
    median, p10, p90, near, far, empty, count = _figures(tool.object_cell(objects, "Car"))
    assert [round(v) for v in (median, p10, p90, near, far, count)] == [4, 0, 11, 8, 2, 152] and empty == 0.25


def test_table_has_one_column_per_set(vod_example):
    tool = _tool()
    root = vod_example / "radar"
    stats = tool.frame_stats(root / "training", "vod", ["00549"])
    text = tool.table([("a", "vod", stats), ("b", "vod", stats)])
    lines = text.splitlines()
    assert lines[0] == "| | a | b |" and all(line.count("|") == 4 for line in lines)
    assert any(line.startswith("| points per Cyclist") for line in lines)
