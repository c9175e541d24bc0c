"""The start-up hook: `rgd3d_plugin::` config bases resolve in a process that imported nothing of ours.

This .venv's install is editable: `rgd3d_plugin_startup.pth` in its site-packages imports `rgd3d_plugin_startup`
(served from the repository root by setuptools' editable finder). Each check runs a fresh interpreter from a
folder outside the repository, PYTHONPATH unset, that imports mmengine and reads the config before anything
imports rgd3d_plugin, as mmdet3d's tools/train.py does (tests/packaging/startup_probe.py).
tests/packaging/test_wheel_configs.py runs the same probe in a wheel install.
"""
import os
import pathlib
import re
import shutil
import subprocess
import sys
import sysconfig

from tests import REPO_ROOT
from tests.packaging.config_results import HOOK_FILES, HOOK_MODULES, result_line, without_scope

PROBE = pathlib.Path(__file__).resolve().with_name("startup_probe.py")

# No custom_imports anywhere in its chain of bases: reading it imports nothing of ours beyond the hook.
MODEL_ONLY = ("_base_ = ['rgd3d_plugin::_base_/models/rgd3d_vod.py']\n"
              "model = dict(pts_bbox_head=dict(loss_gaussian=dict(loss_weight=0.5)))\n")
# docs/drop_in.md's user config: its custom_imports import the plugin, but only after mmengine has read the base.
DROP_IN = ("_base_ = ['rgd3d_plugin::rgd3d/rgd3d_vod.py']\n"
           "custom_imports = dict(imports=['rgd3d_plugin'], allow_failed_imports=False)\n")


def _env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "RGD3D_NO_STARTUP_HOOK")}
    return {**env, **extra}


def _probe(tmp_path, user_text: str, reference: str, **env: str) -> dict:
    (tmp_path / "my_experiment.py").write_text(user_text)
    proc = subprocess.run([sys.executable, str(PROBE), "my_experiment.py", str(REPO_ROOT / "configs" / reference)],
                          cwd=tmp_path, env=_env(**env), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return result_line(proc.stdout)


def test_start_up_runs_the_hook_and_imports_nothing_heavy(tmp_path):
    pth = pathlib.Path(sysconfig.get_paths()["purelib"]) / "rgd3d_plugin_startup.pth"
    assert pth.read_text() == "import rgd3d_plugin_startup\n", "reinstall: pip install --no-build-isolation -e ."
    proc = subprocess.run([sys.executable, "-X", "importtime", "-c", "pass"], cwd=tmp_path, env=_env(),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    imported = [m.group(1).strip() for m in re.finditer(r"^import time:\s*\d+ \|\s*\d+ \|(.*)$", proc.stderr, re.M)]
    assert "rgd3d_plugin_startup" in imported
    heavy = [name for name in imported if name.split(".")[0] in ("torch", "mmengine", "numpy", "rgd3d_plugin")]
    assert heavy == []


def test_a_base_resolves_in_a_process_that_imported_only_mmengine(tmp_path):
    result = _probe(tmp_path, MODEL_ONLY, "_base_/models/rgd3d_vod.py")
    assert result["at_start_up"] == HOOK_MODULES  # loaded by path: the package's __init__ did not run
    package = REPO_ROOT / "rgd3d_plugin"
    assert result["files"] == {"rgd3d_plugin_startup": str(REPO_ROOT / "rgd3d_plugin_startup.py"),
                               **{f"rgd3d_plugin_startup.{name}": str(package.joinpath(*path.split("/")))
                                  for name, path in HOOK_FILES.items()}}
    assert "rgd3d_plugin" not in result["after_mmengine"]
    assert result["entry"] == "rgd3d_plugin_startup.config_provider"
    assert result["error"] is None
    # mmengine found the package folder through the hook's module: the lookup imported neither the plugin nor torch.
    assert "rgd3d_plugin" not in result["after_read"] and "torch" not in result["after_read"]
    user, ours = result["user"], result["reference"]
    assert user["model"]["_scope_"] == "rgd3d_plugin"
    assert user["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"] == 0.5
    assert ours["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"] != 0.5
    user = without_scope(user)
    user["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"] = \
        ours["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"]
    assert user == ours  # everything else is the repository's config, read by path


def test_the_drop_in_config_reads_before_its_custom_imports_run(tmp_path):
    result = _probe(tmp_path, DROP_IN, "rgd3d/rgd3d_vod.py")
    assert "rgd3d_plugin" not in result["after_mmengine"]
    assert result["error"] is None
    assert "rgd3d_plugin" in result["after_read"]  # the config's own custom_imports, run after the base was read
    user, ours = without_scope(result["user"]), result["reference"]
    assert user.pop("custom_imports")["imports"] == ["rgd3d_plugin"]
    assert ours.pop("custom_imports")["imports"] == ["rgd3d_plugin.engine"]
    assert user == ours


def test_opting_out_brings_back_mmengines_refusal(tmp_path):
    result = _probe(tmp_path, MODEL_ONLY, "_base_/models/rgd3d_vod.py", RGD3D_NO_STARTUP_HOOK="1")
    # Imported by the .pth, it read its switch (the one rule of integration/switches.py) and did nothing else.
    assert result["at_start_up"] == ["rgd3d_plugin_startup", "rgd3d_plugin_startup.switches"]
    assert result["entry"] is None
    assert result["error"] == "mmengine does not support to load rgd3d_plugin config."


def test_a_failing_hook_warns_once_and_start_up_goes_on(tmp_path):
    # The hook alone, without the package folder beside it; -S: no site-packages, so no installed hook runs first.
    (tmp_path / "alone").mkdir()
    shutil.copy(REPO_ROOT / "rgd3d_plugin_startup.py", tmp_path / "alone")
    code = "import sys; sys.path.insert(0, 'alone'); import rgd3d_plugin_startup; print('STARTED')"
    proc = subprocess.run([sys.executable, "-S", "-c", code], cwd=tmp_path, env=_env(), capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "STARTED", proc.stderr
    assert proc.stderr.count("RuntimeWarning: rgd3d_plugin's start-up hook could not run") == 1, proc.stderr
    assert "RGD3D_NO_STARTUP_HOOK=1" in proc.stderr


def test_the_package_imported_before_mmengine_leaves_the_hooks_entry_and_no_finder(tmp_path):
    # Both the hook and the package's __init__ await mmengine's config utilities: each finder fires once.
    (tmp_path / "my_experiment.py").write_text(MODEL_ONLY)
    code = ("import sys, rgd3d_plugin\n"
            "from mmengine.config import Config\n"
            "from mmengine.config.utils import MODULE2PACKAGE\n"
            "cfg = Config.fromfile('my_experiment.py')\n"
            "left = [f for f in sys.meta_path if getattr(f, 'name', None) == 'mmengine.config.utils']\n"
            "weight = cfg.model.pts_bbox_head.loss_gaussian.loss_weight\n"
            "print('RESULT', MODULE2PACKAGE['rgd3d_plugin'], weight, left)\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    assert result == "RESULT rgd3d_plugin_startup.config_provider 0.5 []"
