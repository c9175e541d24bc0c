"""The one definition of the shared data folder: $RGD3D_SHARED_DATA, else ../shared/data."""
import os
import pathlib

from rgd3d_plugin.datasets.synthetic.calibration import fallback_calib_text
from rgd3d_plugin.datasets.synthetic.profiles import get_profile
from rgd3d_plugin.runtime.shared_data import SHARED_DATA_ENV, shared_data_dir
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT


def test_default_is_beside_the_base_and_the_variable_wins(tmp_path, monkeypatch):
    monkeypatch.delenv(SHARED_DATA_ENV, raising=False)
    base = tmp_path / "checkout"
    assert shared_data_dir(base) == tmp_path / "shared" / "data"
    assert shared_data_dir(str(base)) == tmp_path / "shared" / "data"
    monkeypatch.chdir(base.parent)
    assert shared_data_dir() == pathlib.Path(os.path.dirname(os.getcwd())) / "shared" / "data"
    monkeypatch.setenv(SHARED_DATA_ENV, str(tmp_path / "elsewhere"))
    assert shared_data_dir(base) == shared_data_dir() == tmp_path / "elsewhere"
    monkeypatch.setenv(SHARED_DATA_ENV, "")  # empty: as if unset
    assert shared_data_dir(base) == tmp_path / "shared" / "data"


def test_make_synthetic_copies_the_calibration_of_the_shared_folder(tmp_path, monkeypatch):
    # The tool finds the calibration file through the same function; the generator looks for no folder.
    profile = get_profile("vod")
    typed = fallback_calib_text(profile).encode()
    fake = tmp_path / "mine" / profile.calib_sample
    fake.parent.mkdir(parents=True)
    fake.write_bytes(typed.replace(b"P0: 1495.468642", b"P0: 1495.468643"))
    tool = load_script(REPO_ROOT / "tools" / "make_synthetic.py")
    for folder, expected in (("mine", fake.read_bytes()), ("absent", typed)):
        monkeypatch.setenv(SHARED_DATA_ENV, str(tmp_path / folder))
        out = tmp_path / f"out_{folder}"
        assert tool.main(["--format", "vod", "--out", str(out), "--frames", "1"]) == 0
        assert (out / "radar/training/calib/00000.txt").read_bytes() == expected
    assert expected != fake.read_bytes()
