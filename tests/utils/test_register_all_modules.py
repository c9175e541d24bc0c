"""register_all_modules, mmengine's entry point: it imports every package that registers something, and makes
'rgd3d_plugin' the default scope only when asked to. In a fresh process, where nothing of the plugin is imported
yet beyond `rgd3d_plugin.utils`."""
import json
import subprocess
import sys

import pytest

from tests import REPO_ROOT

# The packages whose import registers this plugin's components (the `locations` of rgd3d_plugin/registry.py).
REGISTERING = ["rgd3d_plugin.apis", "rgd3d_plugin.datasets", "rgd3d_plugin.datasets.transforms",
               "rgd3d_plugin.engine.hooks", "rgd3d_plugin.engine.runner", "rgd3d_plugin.evaluation",
               "rgd3d_plugin.models", "rgd3d_plugin.visualization.vis_backend"]

# argv[1]: REGISTERING as JSON. Prints one JSON object of what the process saw before and after each call.
_CHECK = r"""
import json, sys
from mmengine.registry import MODELS, DefaultScope
from rgd3d_plugin.utils import register_all_modules

wanted = json.loads(sys.argv[1])
seen = {"before": [name for name in wanted if name in sys.modules]}
register_all_modules(init_default_scope=False)
seen["imported"] = [name for name in wanted if name in sys.modules]
seen["scope_without"] = DefaultScope.get_current_instance() is not None
register_all_modules()
seen["scope"] = DefaultScope.get_current_instance().scope_name
# A type without a scope prefix, built from mmengine's root registry, is looked up in the default scope's.
with MODELS.switch_scope_and_registry(None) as registry:
    found = registry.get("RadarGaussianDet3D")
seen["found"] = None if found is None else f"{found.__module__}.{found.__name__}"
print(json.dumps(seen))
"""


@pytest.mark.slow  # a fresh interpreter that imports every registering room (torch, mmengine)
def test_it_imports_every_registering_package_and_sets_the_scope_only_when_asked():
    done = subprocess.run([sys.executable, "-c", _CHECK, json.dumps(REGISTERING)], capture_output=True, text=True,
                          cwd=REPO_ROOT, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen["before"] == []
    assert seen["imported"] == REGISTERING
    assert seen["scope_without"] is False
    assert seen["scope"] == "rgd3d_plugin"
    assert seen["found"] == "rgd3d_plugin.models.detectors.radar_gaussian_det3d.RadarGaussianDet3D"
