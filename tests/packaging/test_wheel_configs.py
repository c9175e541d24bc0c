"""A non-editable install ships the configs where mmengine's `rgd3d_plugin::` prefix finds them.

Builds an sdist (so MANIFEST.in is exercised) and a wheel from it, installs the wheel into a throw-away venv
that borrows this interpreter's site-packages through a .pth file (torch, mmengine, ... are not installed a
second time), and from a directory outside the repository builds the model of docs/drop_in.md's `installed`
snippet and runs one training step, and reads a `rgd3d_plugin::` base in a process that imported only mmengine
(the start-up hook, tests/packaging/startup_probe.py).
"""
import math
import os
import pathlib
import subprocess
import sys
import sysconfig
import textwrap
import zipfile

import pytest

from tests import REPO_ROOT
from tests.interop.doc_configs import config_snippets
from tests.packaging.config_results import HOOK_MODULES, result_line

pytestmark = pytest.mark.slow


def _doc_snippets():
    return config_snippets(REPO_ROOT / "docs" / "drop_in.md")


def _run(cmd, cwd, env=None):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, f"{cmd} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _clean_env():
    """This environment without anything that would put the source tree on the path."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "RGD3D_NO_STARTUP_HOOK")}
    env["OMP_NUM_THREADS"] = "1"
    return env


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> pathlib.Path:
    out = tmp_path_factory.mktemp("dist")
    build_sdist = "import sys; from setuptools import build_meta; print(build_meta.build_sdist(sys.argv[1]))"
    sdist = out / _run([sys.executable, "-c", build_sdist, out], cwd=REPO_ROOT, env=_clean_env()).stdout.split()[-1]
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-build-isolation", "--no-deps", "--no-index", "-w", out,
          sdist], cwd=out, env=_clean_env())
    wheels = sorted(out.glob("rgd3d_plugin-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def test_wheel_holds_every_config_and_the_op_library(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    configs = sorted(p.relative_to(REPO_ROOT).as_posix() for p in (REPO_ROOT / "configs").rglob("*.py"))
    assert configs
    missing = [c for c in configs if f"rgd3d_plugin/.mim/{c}" not in names]
    assert not missing, missing
    assert "rgd3d_plugin/.mim/model-index.yml" in names  # mmengine reads it before `.mim/configs/<path>`
    assert any(n.startswith("rgd3d_plugin/_C") and n.endswith(".so") for n in names)
    # The start-up hook at the wheel's top level, which installs into site-packages itself.
    assert {"rgd3d_plugin_startup.pth", "rgd3d_plugin_startup.py"} <= names
    assert zipfile.ZipFile(wheel).read("rgd3d_plugin_startup.pth") == b"import rgd3d_plugin_startup\n"


USER_SCRIPT = textwrap.dedent("""
    import json, pathlib, sys
    import torch
    import rgd3d_plugin  # makes the `rgd3d_plugin::` config prefix known to mmengine
    from mmengine.config import Config
    from mmengine.optim import build_optim_wrapper
    from mmengine.registry import DefaultScope
    from mmengine.structures import InstanceData
    from rgd3d_plugin.registry import MODELS
    from rgd3d_plugin.structures import Det3DDataSample

    site = pathlib.Path(sys.argv[1]).resolve()
    assert pathlib.Path(rgd3d_plugin.__file__).resolve().is_relative_to(site), rgd3d_plugin.__file__
    cfg = Config.fromfile('configs/my_experiment.py')
    torch.manual_seed(0)
    with DefaultScope.overwrite_default_scope(cfg.default_scope):
        model = MODELS.build(cfg.model)
        optim_wrapper = build_optim_wrapper(model, cfg.optim_wrapper)
    model.init_weights()
    gen = torch.Generator().manual_seed(0)
    xyz = torch.rand(300, 3, generator=gen) * torch.tensor([40.0, 40.0, 3.0]) + torch.tensor([5.0, -20.0, -2.0])
    points = torch.cat([xyz, torch.randn(300, 4, generator=gen)], 1)
    sample = Det3DDataSample()
    sample.gt_instances_3d = InstanceData(bboxes_3d=torch.tensor([[20.0, 0.0, -1.0, 4.0, 1.8, 1.5, 0.3]]),
                                          labels_3d=torch.tensor([0]))
    before = [p.detach().clone() for p in model.parameters()]
    log_vars = model.train_step(dict(inputs=dict(points=[points]), data_samples=[sample]), optim_wrapper)
    changed = sum(not torch.equal(a, b) for a, b in zip(before, model.parameters()))
    packaged = sorted(pathlib.Path(rgd3d_plugin.__file__).parent.glob('.mim/configs/rgd3d/*.py'))
    print('RESULT ' + json.dumps(dict(
        loss={k: float(torch.as_tensor(v).detach()) for k, v in log_vars.items()}, changed=changed,
        loss_weight=cfg.model.pts_bbox_head.loss_gaussian.loss_weight, packaged=[str(p) for p in packaged])))
""")


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory):
    """(python, site-packages) of a throw-away venv with the wheel installed."""
    root = tmp_path_factory.mktemp("installed")
    venv = root / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=root)
    python = venv / "bin" / "python"
    site = pathlib.Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             cwd=root).stdout.strip())
    # Borrow torch, mmengine, numpy, ... from this interpreter; the plugin itself comes only from the wheel.
    # A path line: the borrowed folder's own .pth files (this .venv's editable install and hook) do not run.
    (site / "borrowed_site_packages.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    # --ignore-installed: with --prefix, pip would otherwise uninstall this interpreter's own rgd3d_plugin.
    _run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--ignore-installed",
          "--prefix", venv, wheel], cwd=root, env=_clean_env())
    return python, site


def test_config_outside_the_repository_builds_and_trains_from_the_installed_package(installed, tmp_path):
    snippet = [s for s in _doc_snippets() if s.target == "installed"]
    assert len(snippet) == 1
    python, site = installed
    project = tmp_path / "my_project"
    (project / "configs").mkdir(parents=True)
    (project / "configs" / "my_experiment.py").write_text(snippet[0].text)
    (project / "train_one_step.py").write_text(USER_SCRIPT)
    proc = _run([python, "train_one_step.py", site], cwd=project, env=_clean_env())
    result = result_line(proc.stdout)
    assert result["loss_weight"] == 0.5  # the user's override on top of the packaged base
    assert result["packaged"] and all(pathlib.Path(p).is_relative_to(site) for p in result["packaged"])
    assert result["loss"]["loss"] > 0 and all(math.isfinite(v) for v in result["loss"].values())  # no NaN, no inf
    assert result["changed"] > 0  # the step updated the model


def test_the_start_up_hook_reads_a_base_in_a_process_that_imported_only_mmengine(installed, tmp_path):
    python, site = installed
    (tmp_path / "my_experiment.py").write_text(
        "_base_ = ['rgd3d_plugin::_base_/models/rgd3d_vod.py']\n"
        "model = dict(pts_bbox_head=dict(loss_gaussian=dict(loss_weight=0.5)))\n")
    proc = _run([python, REPO_ROOT / "tests" / "packaging" / "startup_probe.py", "my_experiment.py",
                 REPO_ROOT / "configs" / "_base_" / "models" / "rgd3d_vod.py"], cwd=tmp_path, env=_clean_env())
    result = result_line(proc.stdout)
    assert result["at_start_up"] == HOOK_MODULES
    assert all(pathlib.Path(f).is_relative_to(site) for f in result["files"].values()), result["files"]
    assert result["entry"] == "rgd3d_plugin_startup.config_provider"
    assert result["error"] is None and "rgd3d_plugin" not in result["after_read"]
    user, ours = result["user"]["model"], result["reference"]["model"]
    assert user["_scope_"] == "rgd3d_plugin" and user["pts_bbox_head"]["loss_gaussian"]["loss_weight"] == 0.5
    assert user["type"] == ours["type"] and set(user) - {"_scope_"} == set(ours)  # the packaged copy of the base
