"""How the suite splits across pytest-xdist workers (`tools/test.sh` runs it with `-n 2 --dist loadgroup`).

A file's tests run on one worker, so that a module-scoped fixture (a trained run, a built wheel) is built
once. The tests that use the session's exported packages (tests/deploy/conftest.py: AOTInductor compiles for
about a minute each) run on one worker together, for the same reason, and so do those of the OpenVINO exports
(tests/deploy/openvino/conftest.py). Tests marked `alone` load the machine
themselves (a busy loop on one core): `tools/test.sh` runs them after the others, by themselves.

xdist hands the groups out in the order of the collected tests, so the groups come longest first (the shared
exports, then those with a `slow` test, then the rest; each group's tests keep their order): a worker that
finishes early then takes short groups, and the run does not end on one long group started last.
Without xdist (plain `pytest`) the marks and the order change nothing a test sees.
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


def _group_of(item: pytest.Item) -> str:
    """The name of the item's `xdist_group` mark (given as `xdist_group(name)` or `xdist_group(name=...)`)."""
    mark = item.get_closest_marker("xdist_group")
    return mark.args[0] if mark.args else mark.kwargs["name"]


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook reads the marks
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(xdist_group(item)))
    slow_groups = {_group_of(item) for item in items if item.get_closest_marker("slow") is not None}

    def rank(item: pytest.Item) -> int:
        group = _group_of(item)
        if group in (EXPORTED_PACKAGES_GROUP, OPENVINO_EXPORTS_GROUP):
            return 0
        return 1 if group in slow_groups else 2

    items.sort(key=rank)  # stable: each group's tests keep their order
