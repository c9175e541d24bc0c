"""Packaging tests: the wheel, its configs, and the environments the project keeps apart.

With RGD3D_NO_SKIP=1 (CI) a skipped test is reported as failed, as in tests/interop.
"""
from rgd3d_plugin.testing.no_skip import pytest_runtest_makereport  # noqa: F401 (a pytest hook)
