"""The interpreter start-up hook's change and its switches, RGD3D_NO_STARTUP_HOOK and RGD3D_NO_CONFIG_TABLE.

Each case runs a fresh interpreter without site-packages' start-up (`-S`), so that no installed hook runs, and
imports the repository's `rgd3d_plugin_startup` as a `.pth` would, then mmengine's config utilities (from this
interpreter's site-packages, put on the path by hand). tests/packaging/test_startup_hook.py checks the installed
hook in this environment, tests/packaging/test_wheel_configs.py in a wheel install.
"""
import os
import subprocess
import sys
import sysconfig

import pytest

from tests import REPO_ROOT
from tests.packaging.config_results import HOOK_MODULES, result_line

START_UP = """
import json, sys
sys.path[:0] = [sys.argv[1], sys.argv[2]]  # the hook beside its package; site-packages for mmengine
import rgd3d_plugin_startup
at_start_up = sorted(name for name in sys.modules if name.startswith("rgd3d_plugin"))
from mmengine.config.utils import MODULE2PACKAGE
print("RESULT " + json.dumps(dict(at_start_up=at_start_up, entry=MODULE2PACKAGE.get("rgd3d_plugin"),
                                  package_imported="rgd3d_plugin" in sys.modules)))
"""
HOOK = "rgd3d_plugin_startup"


def _start(tmp_path, **switches):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH" and not k.startswith("RGD3D_NO_")}
    proc = subprocess.run([sys.executable, "-S", "-c", START_UP, str(REPO_ROOT), sysconfig.get_paths()["purelib"]],
                          cwd=tmp_path, env={**env, **switches}, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return result_line(proc.stdout), proc.stderr


def test_the_hook_names_the_package_once_mmengine_loads_without_importing_it(tmp_path):
    result, stderr = _start(tmp_path)
    assert result == dict(at_start_up=HOOK_MODULES, entry=f"{HOOK}.config_provider", package_imported=False), stderr


@pytest.mark.parametrize("switch, loaded", [
    ("RGD3D_NO_STARTUP_HOOK", [HOOK, f"{HOOK}.switches"]),  # nothing but the switch's rule
    ("RGD3D_NO_CONFIG_TABLE", [HOOK, f"{HOOK}.config_table", f"{HOOK}.startup_hook", f"{HOOK}.switches"]),
])
def test_each_switch_turns_the_entry_off(tmp_path, switch, loaded):
    result, stderr = _start(tmp_path, **{switch: "1"})
    assert result == dict(at_start_up=loaded, entry=None, package_imported=False), stderr
    assert "Warning" not in stderr


def test_a_bad_switch_value_warns_once_and_start_up_goes_on(tmp_path):
    result, stderr = _start(tmp_path, RGD3D_NO_STARTUP_HOOK="yes")
    assert result["entry"] is None
    assert stderr.count("RuntimeWarning: rgd3d_plugin's start-up hook could not run") == 1, stderr
    assert "RGD3D_NO_STARTUP_HOOK='yes': expected 1 (off) or 0 (on)" in stderr
