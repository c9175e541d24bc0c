"""Interoperability tests against the real MMDetection3D 1.4 (mmdet 3.3, mmcv 2.1).

They run in the separate environment made by tools/setup_mmdet3d_env.sh
(`.mmdet3d-venv/bin/python -m pytest tests/interop`); in the project's .venv, every test that needs mmdet3d
skips and says so. With RGD3D_NO_SKIP=1 (CI) a skip is a failure (tests/no_skip.py, loaded by tests/conftest.py):
CI must prove the tests ran.
"""
import os

import pytest
import torch

from tests.integration.log_notes import notes  # noqa: F401 (a fixture of test_scope_substitution.py)

# mmdet3d's KITTI metric computes rotated IoUs with numba.cuda kernels; without a GPU numba's simulator runs
# them on the CPU. Read when numba.cuda is first imported, so it is set before any test imports mmdet3d.
if not torch.cuda.is_available():
    os.environ.setdefault("NUMBA_ENABLE_CUDASIM", "1")

SETUP_HINT = ("run `bash tools/setup_mmdet3d_env.sh`, then `.mmdet3d-venv/bin/python -m pytest tests/interop`")


@pytest.fixture(scope="session")
def mmdet3d():
    """The mmdet3d package with its registries initialised in scope 'mmdet3d', or a skip saying how to get it."""
    try:
        import mmdet3d as package
        from mmdet3d.utils import register_all_modules
    except ImportError as err:
        pytest.skip(f"mmdet3d is not importable in this environment ({err}); {SETUP_HINT}")
    register_all_modules(init_default_scope=False)
    return package
