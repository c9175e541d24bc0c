"""Every child registry finds what this plugin registers into it from its own `locations`, in a fresh process.

A lookup must not depend on `custom_imports` or on another registry's import having run first, nor on
mmengine's fallback (`<scope>.utils.register_all_modules`), which these checks switch off.
"""
import json
import subprocess
import sys

import pytest

# Everything registered, by registry attribute, after the mmengine entry point imported every room.
_ALL_NAMES = """
import json
from mmengine.registry import Registry
import rgd3d_plugin.registry as registries
from rgd3d_plugin.utils import register_all_modules
register_all_modules(init_default_scope=False)
print(json.dumps({attr: sorted(reg.module_dict) for attr, reg in vars(registries).items()
                  if isinstance(reg, Registry)}))
"""

# One registry's lookups with nothing of the plugin imported beyond the registry module, and no fallback.
_LOOKUP = """
import json, sys
import mmengine.config.utils
import rgd3d_plugin.registry as registries
mmengine.config.utils.MODULE2PACKAGE.pop("rgd3d_plugin", None)
registry = getattr(registries, sys.argv[1])
missing = [name for name in json.loads(sys.argv[2]) if registry.get(name) is None]
print(json.dumps(missing))
"""

# A registry with no location, looked up in the plugin's scope: mmengine's fallback imports `<scope>.utils`.
_FALLBACK = """
import sys
import rgd3d_plugin.registry as registries
assert "rgd3d_plugin.models" not in sys.modules
assert registries.LOOPS.get("EpochBasedTrainLoop") is not None
print(sorted(name for name in ("rgd3d_plugin.models", "rgd3d_plugin.engine", "rgd3d_plugin.apis")
             if name in sys.modules))
"""


def _python(code: str, *args: str) -> str:
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def registered():
    return json.loads(_python(_ALL_NAMES))


def test_the_registries_this_plugin_fills_are_the_expected_ones(registered):
    filled = sorted(attr for attr, names in registered.items() if names)
    assert filled == ["DATASETS", "HOOKS", "INFERENCERS", "METRICS", "MODELS", "RUNNERS", "TASK_UTILS",
                      "TRANSFORMS", "VISBACKENDS"]
    assert {"RGD3DRunner", "RadarGaussianDet3D", "VoDMetric", "OptionalTensorboardVisBackend"} <= {
        name for names in registered.values() for name in names}


@pytest.mark.parametrize("attr", ["DATASETS", "HOOKS", "INFERENCERS", "METRICS", "MODELS", "RUNNERS",
                                  "TASK_UTILS", "TRANSFORMS", "VISBACKENDS"])
def test_each_registry_finds_its_components_from_its_locations(registered, attr):
    assert registered[attr], f"{attr}: nothing registered"
    assert json.loads(_python(_LOOKUP, attr, json.dumps(registered[attr]))) == []


def test_a_registry_without_location_falls_back_on_register_all_modules():
    assert _python(_FALLBACK) == str(["rgd3d_plugin.apis", "rgd3d_plugin.engine", "rgd3d_plugin.models"])
