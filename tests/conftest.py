"""Shared test fixtures and markers."""
import os
import pathlib
import subprocess
import sys

import pytest
import torch

from rgd3d_plugin.utils.shared_data import SHARED_DATA_ENV, shared_data_dir

REPO_ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED_DATA = shared_data_dir(REPO_ROOT)
DEMO_DIR_ENV = "RGD3D_DEMO_DIR"


def pytest_collection_modifyitems(config, items):
    skip_cuda = pytest.mark.skip(reason="needs a CUDA device and the CUDA build of rgd3d_plugin._C")
    if not torch.cuda.is_available():
        for item in items:
            if "needs_cuda" in item.keywords:
                item.add_marker(skip_cuda)


@pytest.fixture(scope="session")
def shared_data() -> pathlib.Path:
    """../shared/data (or $RGD3D_SHARED_DATA), or a skip with a clear message when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real sample frames not found at {SHARED_DATA} (set {SHARED_DATA_ENV})")
    return SHARED_DATA


@pytest.fixture(scope="session")
def vod_example(shared_data) -> pathlib.Path:
    path = shared_data / "vod_example"
    if not path.is_dir():
        pytest.skip(f"VoD sample frames not found at {path}")
    return path


@pytest.fixture(scope="session")
def tj4d_sample(shared_data) -> pathlib.Path:
    path = shared_data / "tj4d_sample"
    if not path.is_dir():
        pytest.skip(f"TJ4D sample frames not found at {path}")
    return path


@pytest.fixture(scope="session")
def demo_dir(tmp_path_factory) -> pathlib.Path:
    """$RGD3D_DEMO_DIR (the work dir of a finished `python tools/demo.py --quick`, as CI sets it), else a quick
    demo run once per session (minutes on 2 cores)."""
    given = os.environ.get(DEMO_DIR_ENV)
    if given and (pathlib.Path(given) / "metrics.json").is_file():
        return pathlib.Path(given)
    work_dir = tmp_path_factory.mktemp("demo")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "demo.py"), "--quick", "--work-dir",
                           str(work_dir)], env=env, capture_output=True, text=True, timeout=1200, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return work_dir
