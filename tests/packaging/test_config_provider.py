"""`rgd3d_plugin::` config bases from the installed package, however it is installed (this .venv's is editable).

Each read runs in a fresh interpreter, from a folder outside the repository, so that nothing of this test
process (its imports, its working directory) can help the lookup.
"""
import os
import subprocess
import sys
import textwrap

import yaml

from tests import REPO_ROOT
from tests.packaging.config_results import result_line, without_scope

USER_CONFIG = textwrap.dedent("""
    _base_ = ['rgd3d_plugin::rgd3d/rgd3d_vod.py']
    model = dict(pts_bbox_head=dict(loss_gaussian=dict(loss_weight=0.5)))
""")

READ = textwrap.dedent("""
    import json, sys
    import rgd3d_plugin  # makes the `rgd3d_plugin::` prefix known to mmengine
    from mmengine.config import Config
    from mmengine.config.utils import MODULE2PACKAGE
    user = Config.fromfile(sys.argv[1]).to_dict()
    ours = Config.fromfile(sys.argv[2]).to_dict()
    print('RESULT ' + json.dumps(dict(user=user, ours=ours, entry=MODULE2PACKAGE['rgd3d_plugin']), default=str))
""")


def _read(tmp_path):
    (tmp_path / "my_experiment.py").write_text(USER_CONFIG)
    # Without the start-up hook (tests/packaging/test_startup_hook.py): `import rgd3d_plugin` alone must do it.
    env = {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, "RGD3D_NO_STARTUP_HOOK": "1"}
    proc = subprocess.run([sys.executable, "-c", READ, "my_experiment.py",
                           str(REPO_ROOT / "configs" / "rgd3d" / "rgd3d_vod.py")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return result_line(proc.stdout)


def test_a_config_outside_the_repository_inherits_the_installed_configs(tmp_path):
    result = _read(tmp_path)
    user, ours = without_scope(result["user"]), result["ours"]
    assert result["entry"] == "rgd3d_plugin.config_provider"  # the package's own, not the start-up hook's
    assert result["user"]["model"]["_scope_"] == "rgd3d_plugin"
    assert user["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"] == 0.5
    assert ours["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"] != 0.5
    # Everything else is the repository's config, read by path.
    user["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"] = \
        ours["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"]
    assert user == ours


def test_the_package_folder_holds_what_mmengine_looks_for():
    mim = REPO_ROOT / "rgd3d_plugin" / ".mim"
    assert (mim / "configs").resolve() == (REPO_ROOT / "configs").resolve()
    assert yaml.safe_load((mim / "model-index.yml").read_text()) == {"Import": []}  # no metafiles: plain paths
