"""Every child registry finds what this plugin registers into it from its own `locations`, in a fresh process.

A lookup must not depend on `custom_imports` or on another registry's import having run first, nor on
mmengine's fallback (`<scope>.utils.register_all_modules`), which these checks switch off.

One interpreter imports mmengine and `rgd3d_plugin.registry`, then forks one child per check before any
lookup: each check starts from exactly the state of a fresh process that imported only those (torch is
imported once, not once per check), and nothing one check imports reaches another.
"""
import json
import subprocess
import sys

import pytest

REGISTRIES = ["DATASETS", "HOOKS", "INFERENCERS", "METRICS", "MODELS", "RUNNERS", "TASK_UTILS", "TRANSFORMS",
              "VISBACKENDS"]

# argv[1]: the registries to look up, as JSON. Prints one JSON object: check name -> the child's result.
_CHECKS = r"""
import json, os, sys, traceback
import mmengine.config.utils
from mmengine.registry import Registry
import rgd3d_plugin.registry as registries


def all_names():
    # Everything registered, by registry attribute, after the mmengine entry point imported every room.
    from rgd3d_plugin.utils import register_all_modules
    register_all_modules(init_default_scope=False)
    return {attr: sorted(reg.module_dict) for attr, reg in vars(registries).items() if isinstance(reg, Registry)}


def lookup(attr):
    # One registry's lookups with nothing of the plugin imported beyond the registry module, and no fallback:
    # the names are the ones the registry holds in a process where every room was imported.
    names = all_names_by_attr[attr]
    mmengine.config.utils.MODULE2PACKAGE.pop("rgd3d_plugin", None)
    registry = getattr(registries, attr)
    return [name for name in names if registry.get(name) is None]


def fallback():
    # A registry with no location, looked up in the plugin's scope: mmengine's fallback imports `<scope>.utils`.
    assert "rgd3d_plugin.models" not in sys.modules
    assert registries.LOOPS.get("EpochBasedTrainLoop") is not None
    return sorted(name for name in ("rgd3d_plugin.models", "rgd3d_plugin.engine", "rgd3d_plugin.apis")
                  if name in sys.modules)


def in_child(check, *args):
    # The check's result (or its traceback) from a forked copy of this process.
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read)
        try:
            out = {"ok": check(*args)}
        except BaseException:
            out = {"error": traceback.format_exc()}
        with os.fdopen(write, "w") as f:
            json.dump(out, f)
        os._exit(0)
    os.close(write)
    with os.fdopen(read) as f:
        text = f.read()
    os.waitpid(pid, 0)
    return json.loads(text) if text else {"error": "the child died without a result"}


results = {"all_names": in_child(all_names)}
all_names_by_attr = results["all_names"].get("ok", {})
for attr in json.loads(sys.argv[1]):
    results[attr] = in_child(lookup, attr)
results["fallback"] = in_child(fallback)
print(json.dumps(results))
"""


@pytest.fixture(scope="module")
def checks():
    done = subprocess.run([sys.executable, "-c", _CHECKS, json.dumps(REGISTRIES)], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _result(checks, name):
    assert "error" not in checks[name], checks[name]["error"]
    return checks[name]["ok"]


def test_the_registries_this_plugin_fills_are_the_expected_ones(checks):
    registered = _result(checks, "all_names")
    filled = sorted(attr for attr, names in registered.items() if names)
    assert filled == REGISTRIES
    assert {"RGD3DRunner", "RadarGaussianDet3D", "VoDMetric", "OptionalTensorboardVisBackend"} <= {
        name for names in registered.values() for name in names}


@pytest.mark.parametrize("attr", REGISTRIES)
def test_each_registry_finds_its_components_from_its_locations(checks, attr):
    assert _result(checks, "all_names")[attr], f"{attr}: nothing registered"
    assert _result(checks, attr) == []


def test_a_registry_without_location_falls_back_on_register_all_modules(checks):
    assert _result(checks, "fallback") == ["rgd3d_plugin.apis", "rgd3d_plugin.engine", "rgd3d_plugin.models"]
