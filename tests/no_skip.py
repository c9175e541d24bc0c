"""The suite's skip policy: with RGD3D_NO_SKIP=1 (CI) a skipped test fails, unless this machine lacks hardware.

A skip means a check did not run, so CI must not pass while one is skipped quietly (a missing data folder, the
VoD devkit, mmdet3d in tests/interop). What a CI machine may lack is allowed, by one narrow mechanism: a skip
raised by `skip_machine_lacks(what)`, called in a test or fixture, or through the `machine_has(condition, what)`
mark (its decorator form) or the `needs_cuda` mark. tests/conftest.py imports the hooks below, so they cover the
whole suite (tests/interop run alone included). A skip at collection time (a whole module) always fails under the
switch.
"""
import os

import pytest

NO_SKIP_ENV = "RGD3D_NO_SKIP"
MACHINE_HAS = "machine_has"
CUDA_MISSING = "a CUDA device (the test needs one and the CUDA build of rgd3d_plugin._C)"
_MACHINE_LACKS = "rgd3d_machine_lacks"  # the attribute that tells the hook a skip is allowed


def skip_machine_lacks(what: str) -> None:
    """Skips the running test because this machine lacks `what` (e.g. "a CPU with native bf16"); allowed in CI."""
    __tracebackhide__ = True  # the skip is reported at the caller's line
    skipped = pytest.skip.Exception(f"this machine lacks {what}")
    setattr(skipped, _MACHINE_LACKS, True)
    raise skipped


def machine_has(condition: bool, what: str) -> pytest.MarkDecorator:
    """A mark that skips the test as MachineLacks unless `condition` holds; `what` is what the machine lacks then."""
    return getattr(pytest.mark, MACHINE_HAS)(condition, what)


def _forbidden() -> bool:
    return os.environ.get(NO_SKIP_ENV) == "1"


def _reason(longrepr) -> str:
    """The reason of a skip report's longrepr ((path, line, message) or text), without pytest's 'Skipped: '."""
    reason = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
    return reason[len("Skipped: "):] if reason.startswith("Skipped: ") else reason


def pytest_configure(config):
    config.addinivalue_line("markers", f"{MACHINE_HAS}(condition, what): skip as MachineLacks unless condition "
                                       "holds; `what` names the hardware or tool the machine lacks then")


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """Skips, before any fixture is set up, the tests whose `machine_has` or `needs_cuda` mark this machine fails."""
    for mark in item.iter_markers(MACHINE_HAS):
        condition, what = mark.args
        if not condition:
            skip_machine_lacks(what)
    if item.get_closest_marker("needs_cuda") is not None:
        import torch  # here, not above: the policy itself needs no torch

        if not torch.cuda.is_available():
            skip_machine_lacks(CUDA_MISSING)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """With $RGD3D_NO_SKIP=1, a skipped test (not an expected failure, not `skip_machine_lacks`) is reported as
    failed. A machine skip of the setup (a mark) is reported at the test, not at the hook that raised it."""
    outcome = yield
    report = outcome.get_result()
    if not report.skipped or hasattr(report, "wasxfail"):
        return
    if call.excinfo is not None and getattr(call.excinfo.value, _MACHINE_LACKS, False):
        if call.when == "setup":
            path, line = item.reportinfo()[:2]
            report.longrepr = (str(path), (line or 0) + 1, _reason(report.longrepr))
        return
    if not _forbidden():
        return
    report.outcome = "failed"
    report.longrepr = f"skipped, but {NO_SKIP_ENV}=1 forbids skips: {_reason(report.longrepr)}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """With $RGD3D_NO_SKIP=1, a module skipped while it is collected is reported as a collection error."""
    outcome = yield
    report = outcome.get_result()
    if _forbidden() and report.skipped:
        report.outcome = "failed"
        report.longrepr = f"skipped at collection, but {NO_SKIP_ENV}=1 forbids skips: {_reason(report.longrepr)}"
