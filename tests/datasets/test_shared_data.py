"""The one definition of the shared data folder: $RGD3D_SHARED_DATA, else ../shared/data."""
import os
import pathlib

from rgd3d_plugin.datasets.synthetic.calibration import load_calibration
from rgd3d_plugin.datasets.synthetic.profiles import get_profile
from rgd3d_plugin.utils.shared_data import SHARED_DATA_ENV, shared_data_dir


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


def test_synthetic_calibration_follows_the_variable(tmp_path, monkeypatch):
    # The installed generator finds the calibration file through the same function, not a path of its own.
    profile = get_profile("vod")
    fake = tmp_path / "mine" / profile.calib_sample
    fake.parent.mkdir(parents=True)
    typed, _ = load_calibration(profile, shared_data=tmp_path / "absent")
    fake.write_bytes(typed.replace(b"P0: 1495.468642", b"P0: 1495.468643"))
    monkeypatch.setenv(SHARED_DATA_ENV, str(tmp_path / "mine"))
    content = load_calibration(profile)[0]
    assert content == fake.read_bytes() and content != typed
    monkeypatch.setenv(SHARED_DATA_ENV, str(tmp_path / "absent"))
    assert load_calibration(profile)[0] == typed
