"""tools/make_synthetic.py and the generator's argument checks."""

import pytest

from rgd3d_plugin.datasets.synthetic import generate_dataset, get_profile
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT


def _make_synthetic():
    return load_script(REPO_ROOT / "tools" / "make_synthetic.py")


def test_cli_writes_the_layout(tmp_path, capsys):
    tool = _make_synthetic()
    assert tool.main(["--format", "vod", "--out", str(tmp_path), "--frames", "3", "--seed", "2",
                      "--radar-scans", "5", "--val-fraction", "0.34"]) == 0
    out = capsys.readouterr().out
    assert "wrote 3 vod frames" in out and "'train': 2, 'val': 1" in out
    assert len(list((tmp_path / "radar_5_scans/training/velodyne").iterdir())) == 3
    assert (tmp_path / "radar/ImageSets/val.txt").read_text() == "00002\n"


def test_cli_reports_bad_input(tmp_path, capsys):
    tool = _make_synthetic()
    assert tool.main(["--format", "tj4d", "--out", str(tmp_path), "--frames", "2", "--radar-scans", "5"]) == 2
    assert "radar_scans for tj4d must be one of (1,)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        tool.parse_args(["--format", "kitti", "--out", str(tmp_path), "--frames", "1"])


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(fmt="nuscenes"), ValueError, "format must be one of"),
    (dict(num_frames=0), ValueError, "frames must be >= 1"),
    (dict(num_frames=2.5), TypeError, "frames must be an int"),
    (dict(seed=-1), ValueError, "seed must be >= 0"),
    (dict(radar_scans=2), ValueError, r"radar_scans for vod must be one of \(1, 3, 5\)"),
    (dict(val_fraction=1.0), ValueError, r"val_fraction must lie in \[0, 1\)"),
])
def test_generator_rejects_bad_arguments(tmp_path, kwargs, error, match):
    args = dict(fmt="vod", out_dir=tmp_path, num_frames=1, seed=0) | kwargs
    with pytest.raises(error, match=match):
        generate_dataset(**args)
    assert not any(tmp_path.iterdir())  # nothing written


def test_unknown_profile():
    with pytest.raises(ValueError, match="format must be one of"):
        get_profile("kitti")
