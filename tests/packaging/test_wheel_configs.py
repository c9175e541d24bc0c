"""A non-editable install ships the configs where mmengine's `rgd3d_plugin::` prefix finds them.

Builds an sdist (so MANIFEST.in is exercised) and a wheel from it, installs the wheel into a throw-away venv
that borrows this interpreter's site-packages through a .pth file (torch, mmengine, ... are not installed a
second time), and from a directory outside the repository builds the model of docs/drop_in.md's `installed`
snippet and runs one training step.
"""
import json
import math
import os
import pathlib
import subprocess
import sys
import sysconfig
import textwrap
import zipfile

import pytest

from rgd3d_plugin.testing.scripts import load_script

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _doc_snippets():
    doc_configs = load_script(REPO_ROOT / "tests" / "interop" / "doc_configs.py")
    return doc_configs.config_snippets(REPO_ROOT / "docs" / "drop_in.md")


def _run(cmd, cwd, env=None):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, f"{cmd} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _clean_env():
    """This environment without anything that would put the source tree on the path."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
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


def test_config_outside_the_repository_builds_and_trains_from_the_installed_package(wheel, tmp_path):
    snippet = [s for s in _doc_snippets() if s.target == "installed"]
    assert len(snippet) == 1
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path)
    python = venv / "bin" / "python"
    site = pathlib.Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             cwd=tmp_path).stdout.strip())
    # Borrow torch, mmengine, numpy, ... from this interpreter; the plugin itself comes only from the wheel.
    (site / "borrowed_site_packages.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    # --ignore-installed: with --prefix, pip would otherwise uninstall this interpreter's own rgd3d_plugin.
    _run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--ignore-installed",
          "--prefix", venv, wheel], cwd=tmp_path, env=_clean_env())
    project = tmp_path / "my_project"
    (project / "configs").mkdir(parents=True)
    (project / "configs" / "my_experiment.py").write_text(snippet[0].text)
    (project / "train_one_step.py").write_text(USER_SCRIPT)
    proc = _run([python, "train_one_step.py", site], cwd=project, env=_clean_env())
    result = json.loads([ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1][len("RESULT "):])
    assert result["loss_weight"] == 0.5  # the user's override on top of the packaged base
    assert result["packaged"] and all(pathlib.Path(p).is_relative_to(site) for p in result["packaged"])
    assert result["loss"]["loss"] > 0 and all(math.isfinite(v) for v in result["loss"].values())  # no NaN, no inf
    assert result["changed"] > 0  # the step updated the model
