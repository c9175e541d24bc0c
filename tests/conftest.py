"""Shared test fixtures, and the skip policy of the whole suite (no_skip.py: RGD3D_NO_SKIP=1 forbids skips)."""
import os
import pathlib
import subprocess
import sys

import pytest

from no_skip import (pytest_configure, pytest_make_collect_report,  # noqa: F401 (pytest hooks)
                     pytest_runtest_makereport, pytest_runtest_setup)
from rgd3d_plugin.runtime.shared_data import SHARED_DATA_ENV, shared_data_dir

REPO_ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED_DATA = shared_data_dir(REPO_ROOT)
DEMO_DIR_ENV = "RGD3D_DEMO_DIR"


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
