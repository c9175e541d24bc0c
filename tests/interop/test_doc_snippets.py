"""Every marked config snippet of the docs (docs/*.md), built literally (see doc_configs.py for the markers);
every python block of docs/drop_in.md is one."""
import copy
import shutil

import pytest
import torch
from mmengine.config import Config

from tests import REPO_ROOT
from tests.interop.doc_configs import config_snippets, python_blocks
from tests.interop.interop_configs import (
    CENTERPOINT,
    build_in_mmdet3d_scope,
    centerpoint_on_vod,
    load_config,
    with_gaussian_pair,
)

DOC = REPO_ROOT / "docs" / "drop_in.md"
PAGES = sorted((REPO_ROOT / "docs").glob("*.md"))
SNIPPETS = [(page.name, s) for page in PAGES for s in config_snippets(page)]
MMDET3D = [s for _, s in SNIPPETS if s.target == "mmdet3d"]
REPO_CONFIGS = [s for _, s in SNIPPETS if s.target.startswith("configs/")]
IDS = {id(s): f"{page}:{s.line}" for page, s in SNIPPETS}


def snippet_id(snippet):
    return IDS[id(snippet)]


def test_every_python_block_of_drop_in_is_a_marked_snippet():
    snippets = config_snippets(DOC)
    assert len(snippets) == python_blocks(DOC)
    targets = [s.target for s in snippets]
    assert targets.count("mmdet3d") >= 4 and "installed" in targets
    assert sum(t.startswith("configs/") for t in targets) >= 2


def test_every_marker_names_a_known_target():
    assert all(s.target in ("mmdet3d", "installed") or (s.target.startswith("configs/") and s.target.endswith(".py"))
               for _, s in SNIPPETS), [s.target for _, s in SNIPPETS]


def test_a_marker_without_its_block_is_an_error(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("text\n<!-- config-test: mmdet3d -->\n\n```python\nx = 1\n```\n")
    with pytest.raises(ValueError, match=r"page.md:2: a config-test marker must be followed by a ```python block"):
        config_snippets(page)
    page.write_text("<!-- config-test: mmdet3d -->\n```python\nx = 1\n")
    with pytest.raises(ValueError, match=r"page.md:2: the ```python block is never closed"):
        config_snippets(page)


def plugin_modules(model) -> set:
    return {type(m).__name__ for m in model.modules() if type(m).__module__.startswith("rgd3d_plugin.")}


def plugin_types(cfg) -> set:
    """The class names of every `type='rgd3d_plugin.X'` in a config, at any depth."""
    if isinstance(cfg, dict):
        own = {cfg["type"].split(".", 1)[1]} if str(cfg.get("type", "")).startswith("rgd3d_plugin.") else set()
        return own.union(*(plugin_types(v) for v in cfg.values()))
    if isinstance(cfg, (list, tuple)):
        return set().union(*(plugin_types(v) for v in cfg))
    return set()


@pytest.mark.parametrize("snippet", MMDET3D, ids=snippet_id)
def test_mmdet3d_snippet_builds(mmdet3d, snippet, tmp_path):
    """Built as mmdet3d's tools build it; every plugin type it names is the plugin's module. With PGE in
    it, the voxel call and the splat give the configured BEV map."""
    path = tmp_path / "my_config.py"
    path.write_text(snippet.text)
    cfg = Config.fromfile(str(path))  # imports custom_imports, as mmdet3d's tools do
    torch.manual_seed(0)
    model = build_in_mmdet3d_scope(cfg.model).eval()
    expected = plugin_types(cfg.model.to_dict())
    assert expected and expected <= plugin_modules(model), (expected, plugin_modules(model))
    if type(model).__module__.startswith("rgd3d_plugin."):  # the plugin's detector builds its parts itself
        foreign = {name: type(m).__module__ for name, m in model.named_children()
                   if not type(m).__module__.startswith("rgd3d_plugin.")}
        assert not foreign, foreign
    if "PointGaussianEncoder" not in expected:
        return
    names = ("pts_voxel_encoder", "pts_middle_encoder") if hasattr(model, "pts_voxel_encoder") \
        else ("voxel_encoder", "middle_encoder")
    encoder_cfg = cfg.model[names[0]]
    lo, hi = torch.tensor(encoder_cfg.point_cloud_range[:3]), torch.tensor(encoder_cfg.point_cloud_range[3:])
    gen = torch.Generator().manual_seed(0)
    points = [torch.cat([lo + (hi - lo) * torch.rand(200, 3, generator=gen),
                         torch.randn(200, encoder_cfg.in_channels - 3, generator=gen)], 1) for _ in range(2)]
    voxels = model.data_preprocessor(dict(inputs=dict(points=points)), False)["inputs"]["voxels"]
    with torch.no_grad():
        gaussians = getattr(model, names[0])(voxels["voxels"], voxels["num_points"], voxels["coors"])
        bev = getattr(model, names[1])(gaussians, voxels["coors"], 2)
    assert bev.shape == (2, 64, *cfg.model[names[1]].output_shape)
    assert bev.abs().amax() > 0


def test_radar_snippet_is_the_model_the_interop_tests_use(mmdet3d, tmp_path):
    """The VoD CenterPoint snippet equals the adaptation of tests/interop/interop_configs.py (with PGE)."""
    radar = [s for s in MMDET3D if "View-of-Delft" in s.text]
    assert len(radar) == 1
    path = tmp_path / "radar.py"
    path.write_text(radar[0].text)
    from_doc = Config.fromfile(str(path)).model.to_dict()
    from_tests = with_gaussian_pair(centerpoint_on_vod(load_config(CENTERPOINT, tmp_path)), "pts_voxel_encoder",
                                    "pts_middle_encoder")

    def normalised(cfg):  # tuples and lists are the same config value
        if isinstance(cfg, dict):
            return {k: normalised(v) for k, v in cfg.items()}
        if isinstance(cfg, (list, tuple)):
            return [normalised(v) for v in cfg]
        return float(cfg) if isinstance(cfg, int) and not isinstance(cfg, bool) else cfg

    assert normalised(from_doc) == normalised(from_tests)


@pytest.mark.parametrize("snippet", REPO_CONFIGS, ids=snippet_id)
def test_repository_config_snippet_builds(snippet, tmp_path):
    """Written at its path in a copy of configs/, so that its relative `_base_` resolves as for a user."""
    from mmengine.registry import DefaultScope

    from rgd3d_plugin.registry import MODELS

    shutil.copytree(REPO_ROOT / "configs", tmp_path / "configs")
    path = tmp_path / snippet.target
    assert not path.exists(), f"{snippet.target} would shadow a real config"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(snippet.text)
    cfg = Config.fromfile(str(path))
    with DefaultScope.overwrite_default_scope(cfg.default_scope):
        model = MODELS.build(copy.deepcopy(cfg.model))
    assert type(model.pts_voxel_encoder).__name__ == cfg.model.pts_voxel_encoder.type.split(".")[-1]
    assert type(model.pts_middle_encoder).__name__ == cfg.model.pts_middle_encoder.type.split(".")[-1]
