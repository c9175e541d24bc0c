"""Every config under configs/ loads and builds its model; the ablation rows and the schedule say what the
paper and docs/reference-implementation.md say."""
import functools
import math

import mmengine.optim  # noqa: F401  (registers mmengine's schedulers)
import pytest
import torch
from mmengine.config import Config
from mmengine.registry import PARAM_SCHEDULERS

from rgd3d_plugin.registry import MODELS
from tests import REPO_ROOT

CONFIGS = REPO_ROOT / "configs"
TOP_LEVEL = sorted(str(p.relative_to(CONFIGS)) for p in CONFIGS.rglob("*.py") if "_base_" not in p.parts)


def _load(path):
    """The config at `path`; a missing `_base_` file raises FileNotFoundError, which fails the test."""
    return Config.fromfile(str(path))


@functools.lru_cache(maxsize=None)
def _build(name):
    """The model of the config `name` (relative to configs/), built once per session."""
    return MODELS.build(_load(CONFIGS / name).model)


def test_a_missing_base_file_fails_the_load(tmp_path):
    """A config whose `_base_` file is absent must fail these tests, not skip them."""
    config = tmp_path / "orphan.py"
    config.write_text("_base_ = ['./not_there.py']\n")
    with pytest.raises(FileNotFoundError):
        _load(config)


@pytest.mark.parametrize("name", TOP_LEVEL)
def test_config_loads_and_builds(name):
    model = _build(name)
    assert sum(p.numel() for p in model.parameters()) > 0
    assert type(model).__name__ == "RadarGaussianDet3D"


def test_paper_model_matches_spec():
    model = _build("rgd3d/rgd3d_vod.py")
    head = model.pts_bbox_head
    assert model.authors_init and head.bgl_xy_in_cells
    assert head.loss_gaussian.a.tolist() == [3.0, 1.0, 1.0]  # VoD's centre factors 9 = a^2 for Car
    assert head.loss_bbox.loss_weight == 0.25
    assert model.pts_bev_proj.in_channels == 384 and model.pts_bev_proj.out_channels == 256
    assert head.test_cfg.min_radius == (4, 0.3, 0.85) and head.test_cfg.post_max_size == 83
    tj4d = _build("rgd3d/rgd3d_tj4d.py")
    assert tj4d.pts_bev_proj.out_channels == 384 and len(tj4d.pts_bbox_head.task_heads) == 4


def test_ablation_rows_switch_the_right_parts():
    for ds in ("tj4d", "vod"):
        rows = {r: _build(f"ablations/table4_{r}_{ds}.py") for r in
                ("a_pillar", "b_gs", "c_gs_lfa", "d_gs_gfa", "e_pge", "f_pillar_bgl", "g_pge_bgl")}
        enc = {r: type(m.pts_voxel_encoder).__name__ for r, m in rows.items()}
        assert enc["a_pillar"] == enc["f_pillar_bgl"] == "PillarFeatureNet"
        splat_rows = ("b_gs", "c_gs_lfa", "d_gs_gfa", "e_pge", "g_pge_bgl")
        assert all(enc[r] == "PointGaussianEncoder" for r in splat_rows)
        lfa = {r: rows[r].pts_voxel_encoder.lfa is not None for r in splat_rows}
        gfa = {r: rows[r].pts_voxel_encoder.gfa is not None for r in lfa}
        assert lfa == dict(b_gs=False, c_gs_lfa=True, d_gs_gfa=False, e_pge=True, g_pge_bgl=True)
        assert gfa == dict(b_gs=False, c_gs_lfa=False, d_gs_gfa=True, e_pge=True, g_pge_bgl=True)
        bgl = {r: m.pts_bbox_head.loss_gaussian is not None for r, m in rows.items()}
        assert [r for r, on in bgl.items() if on] == ["f_pillar_bgl", "g_pge_bgl"]
    attrs = {r: _load(CONFIGS / f"ablations/table3_{r}_tj4d.py").model.pts_voxel_encoder.gaussian_cfg
             for r in ("a_offset_opacity", "b_opacity", "c_scale_rotation")}
    assert attrs["a_offset_opacity"].max_offset > 0 and attrs["a_offset_opacity"].pred_opacities
    assert attrs["b_opacity"].max_offset == 0 and attrs["b_opacity"].pred_opacities
    assert attrs["c_scale_rotation"].max_offset == 0 and not attrs["c_scale_rotation"].pred_opacities
    for r in attrs:
        assert _build(f"ablations/table3_{r}_tj4d.py").pts_bbox_head.loss_gaussian is None


def test_schedule_matches_spec_formula():
    """Simulate the configured schedulers over 3 epochs of 300 iterations against the closed form of ref §21."""
    cfg = Config.fromfile(str(CONFIGS / "_base_" / "schedules" / "rgd3d_24e.py"))
    assert cfg.optim_wrapper.optimizer.type == "AdamW" and cfg.optim_wrapper.optimizer.weight_decay == 0.01
    assert cfg.optim_wrapper.clip_grad.max_norm == 35 and cfg.train_cfg.max_epochs == 24
    lr0 = cfg.optim_wrapper.optimizer.lr
    opt = torch.optim.AdamW([torch.nn.Parameter(torch.zeros(1))], lr=lr0)
    scheds = [PARAM_SCHEDULERS.build(dict(s, optimizer=opt)) for s in cfg.param_scheduler]
    iters_per_epoch = 300
    for epoch in range(3):
        cosine = lr0 * 1e-3 + 0.5 * (lr0 - lr0 * 1e-3) * (1 + math.cos(math.pi * epoch / 24))
        for i in range(iters_per_epoch):
            it = epoch * iters_per_epoch + i
            warm = 1 - (1 - it / 500) * (2 / 3) if it < 500 else 1.0
            # mmengine chains the cosine step onto the warmed-up rate, so eta_min is not scaled by the warm-up
            # factor across an epoch boundary: a 2e-6 relative deviation from mmcv's exact product.
            assert opt.param_groups[0]["lr"] == pytest.approx(cosine * warm, rel=1e-5), (epoch, i)
            opt.step()  # no gradients: only the order optimizer -> scheduler matters here
            for s in scheds:
                if not s.by_epoch:
                    s.step()
        for s in scheds:
            if s.by_epoch:
                s.step()
