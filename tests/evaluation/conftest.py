"""The VoD devkit's interpreter for the devkit-equality tests: a skip when absent, an error where it is required."""
import os
import pathlib

import pytest

from rgd3d_plugin.testing.vod_devkit import (DEVKIT_PYTHON_ENV, DEVKIT_REQUIRED_ENV, DEVKIT_SETUP_SCRIPT,
                                             find_devkit_python)

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def vod_devkit_python() -> str:
    """`.devkit-venv/bin/python` of this checkout (or `$RGD3D_VOD_DEVKIT_PYTHON`).

    Skips when it does not exist, unless `RGD3D_REQUIRE_VOD_DEVKIT=1` (as in CI): then the tests fail.
    """
    python = find_devkit_python(REPO_ROOT)
    if os.path.isfile(python):
        return python
    reason = (f"VoD devkit environment not found at {python}: create it with `bash {DEVKIT_SETUP_SCRIPT}` "
              f"(or set {DEVKIT_PYTHON_ENV})")
    if os.environ.get(DEVKIT_REQUIRED_ENV) == "1":
        pytest.fail(f"{reason}; {DEVKIT_REQUIRED_ENV}=1 requires it", pytrace=False)
    pytest.skip(reason)
