"""Shared test fixtures (real sample frames, the quick demo, the VoD devkit), the skip policy of the whole
suite (no_skip.py: RGD3D_NO_SKIP=1 forbids skips), its split across xdist workers (parallel.py) and the seeding of
every test."""
import fcntl
import os
import pathlib
import random
import subprocess
import sys

import numpy as np
import pytest
import torch

from rgd3d_plugin.runtime.shared_data import SHARED_DATA_ENV, shared_data_dir
from rgd3d_plugin.testing.vod_devkit import (
    DEVKIT_PYTHON_ENV,
    DEVKIT_REQUIRED_ENV,
    DEVKIT_SETUP_SCRIPT,
    find_devkit_python,
)
from tests import REPO_ROOT
from tests.no_skip import (  # noqa: F401 (pytest hooks)
    pytest_configure,
    pytest_make_collect_report,
    pytest_runtest_makereport,
    pytest_runtest_setup,
)
from tests.parallel import pytest_collection_modifyitems  # noqa: F401 (pytest hook)

SHARED_DATA = shared_data_dir(REPO_ROOT)
DEMO_DIR_ENV = "RGD3D_DEMO_DIR"
TEST_SEED = 0


def _seed_everything() -> None:
    torch.manual_seed(TEST_SEED)
    np.random.seed(TEST_SEED)
    random.seed(TEST_SEED)


@pytest.fixture(autouse=True, scope="module")
def _seeded_module_state():
    """A test file's module-scoped fixtures start from the same global random state, whatever file ran before."""
    _seed_everything()


@pytest.fixture(autouse=True)
def _seeded_test_state():
    """Every test starts from the same global random state (torch, numpy, random), whatever ran before it on its
    xdist worker: a randomly initialised model is then the same in every run and every split of the suite."""
    _seed_everything()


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
    demo run once per session (minutes on 2 cores): under xdist, the first worker to need it runs it in the
    folder the workers share, and the others wait for it (a file lock) and reuse it."""
    given = os.environ.get(DEMO_DIR_ENV)
    if given and (pathlib.Path(given) / "metrics.json").is_file():
        return pathlib.Path(given)
    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent  # the run's folder above every worker's own
    work_dir = shared / "quick_demo"
    with open(shared / "quick_demo.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (work_dir / "metrics.json").is_file():
            env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))
            proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "demo.py"), "--quick", "--work-dir",
                                   str(work_dir)], env=env, capture_output=True, text=True, timeout=1200,
                                  cwd=REPO_ROOT)
            assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return work_dir


@pytest.fixture(scope="session")
def demo_checkpoint(demo_dir) -> pathlib.Path:
    """The quick demo's last checkpoint."""
    return pathlib.Path((demo_dir / "train" / "last_checkpoint").read_text().strip())


@pytest.fixture(scope="session")
def vod_devkit_python() -> str:
    """`.devkit-venv/bin/python` of this checkout (or `$RGD3D_VOD_DEVKIT_PYTHON`), for the devkit-equality tests.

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
