"""`rgd3d_plugin::` config bases from the installed package, however it is installed (this .venv's is editable).

Each read runs in a fresh interpreter, from a folder outside the repository, so that nothing of this test
process (its imports, its working directory) can help the lookup.
"""
import json
import os
import pathlib
import subprocess
import sys
import textwrap

import yaml

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]

USER_CONFIG = textwrap.dedent("""
    _base_ = ['rgd3d_plugin::rgd3d/rgd3d_vod.py']
    model = dict(pts_bbox_head=dict(loss_gaussian=dict(loss_weight=0.5)))
""")

READ = textwrap.dedent("""
    import json, sys
    import rgd3d_plugin  # makes the `rgd3d_plugin::` prefix known to mmengine
    from mmengine.config import Config
    user = Config.fromfile(sys.argv[1]).to_dict()
    ours = Config.fromfile(sys.argv[2]).to_dict()
    print('RESULT ' + json.dumps(dict(user=user, ours=ours), default=str))
""")


def _read(tmp_path):
    (tmp_path / "my_experiment.py").write_text(USER_CONFIG)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-c", READ, "my_experiment.py",
                           str(REPO_ROOT / "configs" / "rgd3d" / "rgd3d_vod.py")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT "):])


def _without_scope(value):
    """The config without the `_scope_` mmengine writes into every typed dict of a `package::` base."""
    if isinstance(value, dict):
        return {k: _without_scope(v) for k, v in value.items() if k != "_scope_"}
    if isinstance(value, list):
        return [_without_scope(v) for v in value]
    return value


def test_a_config_outside_the_repository_inherits_the_installed_configs(tmp_path):
    result = _read(tmp_path)
    user, ours = _without_scope(result["user"]), result["ours"]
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
