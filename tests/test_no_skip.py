"""The skip policy of tests/no_skip.py, run on a tiny suite in a fresh pytest: with RGD3D_NO_SKIP=1 a skip fails,
except where this machine lacks hardware (`skip_machine_lacks`, `machine_has`), and an expected failure stays one."""
import os
import re
import subprocess
import sys
import textwrap

from tests import REPO_ROOT
from tests.no_skip import NO_SKIP_ENV

CONFTEST = f"""
import sys
sys.path.insert(0, {str(REPO_ROOT)!r})
from tests.no_skip import (pytest_configure, pytest_make_collect_report,  # noqa: F401 (pytest hooks)
                           pytest_runtest_makereport, pytest_runtest_setup)
"""

SUITE = """
import pytest
from tests.no_skip import machine_has, skip_machine_lacks


@pytest.fixture
def data_folder():
    pytest.skip("sample frames not found")


def test_data(data_folder):
    pass


def test_devkit():
    pytest.skip("devkit not found")


def test_machine():
    skip_machine_lacks("a quantum chip")


@machine_has(False, "a second quantum chip")
def test_marked():
    raise AssertionError("a failed machine_has mark must skip before the test runs")


@machine_has(True, "nothing")
def test_marked_and_present():
    pass


@pytest.mark.xfail(reason="known", strict=True)
def test_expected_failure():
    assert False
"""


def _run(tmp_path, forbid: bool) -> str:
    (tmp_path / "conftest.py").write_text(CONFTEST)
    (tmp_path / "test_policy.py").write_text(textwrap.dedent(SUITE))
    (tmp_path / "test_skipped_module.py").write_text("import pytest\npytest.skip('no such tool', "
                                                     "allow_module_level=True)\n")
    env = {k: v for k, v in os.environ.items() if k != NO_SKIP_ENV}
    if forbid:
        env[NO_SKIP_ENV] = "1"
    proc = subprocess.run([sys.executable, "-m", "pytest", "-rA", "-p", "no:cacheprovider", "-o", "addopts=",
                           "--continue-on-collection-errors", "--rootdir", str(tmp_path), str(tmp_path)],
                          cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    return proc.stdout


def _outcomes(stdout: str) -> dict:
    """{'passed': n, 'failed': n, ...} from pytest's last line."""
    return {word: int(n) for n, word in re.findall(r"(\d+) (\w+)", stdout.strip().splitlines()[-1])}


def test_without_the_switch_every_skip_is_a_skip(tmp_path):
    out = _run(tmp_path, forbid=False)
    assert _outcomes(out) == dict(passed=1, skipped=5, xfailed=1), out


def test_with_the_switch_only_the_machine_skips_remain(tmp_path):
    out = _run(tmp_path, forbid=True)
    assert _outcomes(out) == dict(failed=1, passed=1, skipped=2, xfailed=1, errors=2), out
    forbidden = f"skipped, but {NO_SKIP_ENV}=1 forbids skips: "
    assert f"{forbidden}devkit not found" in out and f"{forbidden}sample frames not found" in out, out
    assert re.search(r"FAILED test_policy.py::test_devkit", out) and "ERROR test_policy.py::test_data" in out, out
    assert f"skipped at collection, but {NO_SKIP_ENV}=1 forbids skips: no such tool" in out, out
    # Reported where the test is: the call in the test, the mark at the test's definition.
    assert re.search(r"SKIPPED \[1\] test_policy.py:\d+: this machine lacks a quantum chip", out), out
    assert re.search(r"SKIPPED \[1\] test_policy.py:\d+: this machine lacks a second quantum chip", out), out
