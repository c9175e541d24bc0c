"""How the suite splits across pytest-xdist workers (`tools/test.sh` runs it with `-n 2 --dist loadgroup`).

A file's tests run on one worker, so that a module-scoped fixture (a trained run, a built wheel) is built
once. The tests that use the session's exported packages (tests/deploy/conftest.py: AOTInductor compiles for
about a minute each) run on one worker together, for the same reason, and so do those of the OpenVINO exports
(tests/deploy/openvino/conftest.py). Tests marked `alone` load the machine
themselves (a busy loop on one core): `tools/test.sh` runs them after the others, by themselves.
Without xdist (plain `pytest`) the marks change nothing.
"""
import pytest

EXPORTED_PACKAGES_GROUP = "exported-packages"
OPENVINO_EXPORTS_GROUP = "openvino-exports"
_EXPORTED_PACKAGE_FIXTURES = frozenset({"demo_package", "pillar_model_and_package"})
_OPENVINO_EXPORT_FIXTURES = frozenset({"openvino_fp32", "openvino_int8"})


def xdist_group(item: pytest.Item) -> str:
    """The worker group of a collected test: the shared-package group, the OpenVINO exports' group (it can run
    beside the other), else its file."""
    fixtures = set(getattr(item, "fixturenames", ()))
    if _EXPORTED_PACKAGE_FIXTURES & fixtures:
        return EXPORTED_PACKAGES_GROUP
    if _OPENVINO_EXPORT_FIXTURES & fixtures:
        return OPENVINO_EXPORTS_GROUP
    return item.nodeid.split("::")[0]


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook reads the marks
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(xdist_group(item)))
