"""A pytest hook for suites that must prove they ran: with RGD3D_NO_SKIP=1 a skipped test is reported as failed.

tests/interop and tests/packaging import it into their conftest (CI sets the variable there, so a missing
environment fails instead of passing quietly).
"""
import os

import pytest

NO_SKIP_ENV = "RGD3D_NO_SKIP"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """With $RGD3D_NO_SKIP=1, a skipped test (not an expected failure) is reported as failed, with its reason."""
    outcome = yield
    report = outcome.get_result()
    if os.environ.get(NO_SKIP_ENV) == "1" and report.skipped and not hasattr(report, "wasxfail"):
        report.outcome = "failed"
        report.longrepr = f"skipped, but {NO_SKIP_ENV}=1 forbids skips: {report.longrepr}"
