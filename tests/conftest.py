"""Shared test fixtures and markers."""
import pathlib

import pytest
import torch

from rgd3d_plugin.utils.shared_data import SHARED_DATA_ENV, shared_data_dir

REPO_ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED_DATA = shared_data_dir(REPO_ROOT)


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
