"""Fixtures of the OpenVINO tests: the quick demo's checkpoint exported by tools/export.py --backend openvino,
once per session in fp32 and in int8 (tests/parallel.py keeps their users on one xdist worker). They skip
where `openvino` is not installed (`pip install -e '.[openvino]'`; CI installs it: RGD3D_NO_SKIP fails
the skip there)."""
import importlib.util

import pytest

from tests.deploy.helpers import DEMO_CONFIG, run_tool

CALIBRATION_FRAMES = 32


def _require_openvino():
    if importlib.util.find_spec("openvino") is None or importlib.util.find_spec("nncf") is None:
        pytest.skip("openvino and nncf are not installed (pip install -e '.[openvino]')")
    from rgd3d_plugin.deploy.openvino.ops_library import ops_library_path

    try:
        ops_library_path()
    except FileNotFoundError as err:
        pytest.skip(str(err))


@pytest.fixture(scope="session")
def openvino_fp32(demo_checkpoint, tmp_path_factory):
    """The demo checkpoint exported in fp32 (the folder), and the tool's output."""
    _require_openvino()
    folder = tmp_path_factory.mktemp("openvino") / "rgd3d_demo_fp32"
    stdout = run_tool("export.py", DEMO_CONFIG, demo_checkpoint, "--backend", "openvino", "--out", folder)
    return folder, stdout


@pytest.fixture(scope="session")
def openvino_int8(demo_dir, demo_checkpoint, tmp_path_factory):
    """The demo checkpoint exported in int8 on CALIBRATION_FRAMES frames of the demo's train split, and the
    tool's output."""
    _require_openvino()
    folder = tmp_path_factory.mktemp("openvino") / "rgd3d_demo_int8"
    stdout = run_tool("export.py", DEMO_CONFIG, demo_checkpoint, "--backend", "openvino", "--precision", "int8",
                      "--calib-frames", CALIBRATION_FRAMES, "--out", folder, "--cfg-options",
                      f"train_dataloader.dataset.data_root={demo_dir / 'data' / 'synthetic_vod'}")
    return folder, stdout
