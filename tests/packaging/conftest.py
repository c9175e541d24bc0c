"""Packaging tests: the wheel, its configs, and the environments the project keeps apart.

With RGD3D_NO_SKIP=1 (CI) a skipped test is reported as failed, as in tests/interop.
"""
import os

import pytest


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """With RGD3D_NO_SKIP=1, a skipped test is reported as failed."""
    outcome = yield
    report = outcome.get_result()
    if os.environ.get("RGD3D_NO_SKIP") == "1" and report.skipped and not hasattr(report, "wasxfail"):
        report.outcome = "failed"
        report.longrepr = f"skipped, but RGD3D_NO_SKIP=1 forbids skips: {report.longrepr}"
