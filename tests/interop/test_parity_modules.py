"""Module parity with mmdet3d 1.4: each of our modules is built from the very config dict mmdet3d builds its own
from (only the type prefixed `rgd3d_plugin.`), takes mmdet3d's weights with a strict load and gives the same
outputs (1e-5) on real radar frames or random maps; voxelization is bit-equal; decoded boxes are equal apart
from exactly tied scores. The table in docs/drop_in.md summarises these tests."""
import copy

import pytest
import torch

from tests.interop.interop_configs import (
    CENTERPOINT,
    CENTERPOINT_BEV,
    POINTPILLARS,
    POINTPILLARS_BEV,
    VOD_CLASSES,
    VOD_TO_NUSCENES,
    build_in_mmdet3d_scope,
    centerpoint_on_vod,
    load_config,
    plugin_type,
    pointpillars_on_tj4d,
)
from tests.interop.interop_frames import (
    TJ4D_POINT_DIMS,
    TJ4D_RANGE,
    VOD_POINT_DIMS,
    VOD_RANGE,
    mmdet3d_batch,
    read_points,
    tj4d_frame_paths,
    vod_frame_paths,
)
from tests.interop.interop_parity import TOL, assert_same_detections, load_strictly, randomize_batch_norms


@pytest.fixture(scope="module")
def models(mmdet3d, tmp_path_factory):
    """The two shipped model dicts, adapted to the radar frames: {'centerpoint': ..., 'pointpillars': ...}."""
    tmp = tmp_path_factory.mktemp("parity")
    return dict(centerpoint=centerpoint_on_vod(load_config(CENTERPOINT, tmp)),
                pointpillars=pointpillars_on_tj4d(load_config(POINTPILLARS, tmp)))


@pytest.fixture(scope="module")
def frames(vod_example, tj4d_sample):
    """Real frames per config: all 3 VoD frames and the first 4 TJ4D frames, range-filtered."""
    return dict(centerpoint=[read_points(p, VOD_POINT_DIMS, VOD_RANGE) for p in vod_frame_paths(vod_example)],
                pointpillars=[read_points(p, TJ4D_POINT_DIMS, TJ4D_RANGE) for p in tj4d_frame_paths(tj4d_sample)[:4]])


def pair(cfg: dict, seed: int = 0):
    """(mmdet3d's module, ours) from one config dict, ours holding mmdet3d's weights (strict load)."""
    torch.manual_seed(seed)
    theirs = build_in_mmdet3d_scope(cfg)
    if hasattr(theirs, "init_weights"):
        theirs.init_weights()
    randomize_batch_norms(theirs, seed)
    ours = build_in_mmdet3d_scope(plugin_type(cfg))
    assert type(ours).__module__.startswith("rgd3d_plugin."), type(ours)
    load_strictly(ours, theirs)
    return theirs, ours


def encoder_keys(name: str):
    return ("pts_voxel_encoder", "pts_middle_encoder", "pts_backbone", "pts_neck") if name == "centerpoint" \
        else ("voxel_encoder", "middle_encoder", "backbone", "neck")


def voxelize(models, frames, name):
    """mmdet3d's data preprocessor on the frames -> its voxel dict (voxels, coors (b, z, y, x), num_points)."""
    preprocessor = build_in_mmdet3d_scope(models[name]["data_preprocessor"]).eval()
    out = preprocessor(dict(inputs=dict(points=[f.clone() for f in frames[name]])), False)
    return out["inputs"]["voxels"]


@pytest.mark.parametrize("name", ["centerpoint", "pointpillars"])
@pytest.mark.parametrize("training", [True, False])
def test_voxelization_layer_is_bit_equal(models, frames, name, training):
    """Frame by frame; training keeps max_voxels[0] voxels, testing max_voxels[1]."""
    cfg = models[name]["data_preprocessor"]
    theirs = build_in_mmdet3d_scope(cfg).voxel_layer.train(training)
    ours = build_in_mmdet3d_scope(dict(type="rgd3d_plugin.Voxelization", **cfg["voxel_layer"])).train(training)
    for points in frames[name]:
        expected = theirs(points.clone())
        got = ours(points.clone())
        assert len(got) == len(expected) == 3
        for x, y in zip(expected, got):
            assert torch.equal(x, y.to(x.dtype))
        assert len(expected[0]) > 50


@pytest.mark.parametrize("name", ["centerpoint", "pointpillars"])
def test_data_preprocessor_voxels_are_bit_equal(models, frames, name):
    cfg = models[name]["data_preprocessor"]
    theirs = build_in_mmdet3d_scope(cfg).eval()
    ours = build_in_mmdet3d_scope(plugin_type(cfg)).eval()
    assert type(ours).__module__.startswith("rgd3d_plugin.")
    batch = dict(inputs=dict(points=frames[name]))
    expected = theirs(copy.deepcopy(batch), False)["inputs"]["voxels"]
    got = ours(copy.deepcopy(batch), False)["inputs"]["voxels"]
    for key in ("voxels", "coors", "num_points"):
        assert torch.equal(expected[key], got[key].to(expected[key].dtype)), key
    assert len(torch.unique(expected["coors"][:, 0])) == len(frames[name])


@pytest.mark.parametrize("name", ["centerpoint", "pointpillars"])
@pytest.mark.parametrize("training", [False, True])
def test_pillar_feature_net(models, frames, name, training):
    voxels = voxelize(models, frames, name)
    theirs, ours = pair(models[name][encoder_keys(name)[0]])
    theirs.train(training), ours.train(training)
    args = (voxels["voxels"], voxels["num_points"], voxels["coors"])
    # Cloned inputs: mmdet3d's legacy decoration overwrites the caller's xyz columns in place.
    expected = theirs(*(a.clone() for a in args))
    torch.testing.assert_close(ours(*(a.clone() for a in args)), expected, **TOL)
    assert expected.abs().amax() > 0.1


@pytest.mark.parametrize("name", ["centerpoint", "pointpillars"])
def test_pointpillars_scatter(models, frames, name):
    voxels = voxelize(models, frames, name)
    theirs, ours = pair(models[name][encoder_keys(name)[1]])
    features = torch.randn(len(voxels["coors"]), 64, generator=torch.Generator().manual_seed(1))
    batch_size = int(voxels["coors"][-1, 0]) + 1
    expected = theirs(features, voxels["coors"], batch_size)
    assert torch.equal(ours(features, voxels["coors"], batch_size), expected)
    assert torch.equal(ours(features, voxels["coors"], voxels["coors"][-1, 0] + 1), expected)  # MVX's tensor B


@pytest.mark.parametrize("name, bev", [("centerpoint", CENTERPOINT_BEV), ("pointpillars", POINTPILLARS_BEV)])
@pytest.mark.parametrize("training", [False, True])
def test_second_and_secondfpn(models, name, bev, training):
    _, _, backbone_key, neck_key = encoder_keys(name)
    backbone, our_backbone = pair(models[name][backbone_key])
    neck, our_neck = pair(models[name][neck_key])
    for module in (backbone, our_backbone, neck, our_neck):
        module.train(training)
    # About a quarter of the configured BEV keeps the test fast; a multiple of the backbone's stride 8 keeps
    # the upsampled levels of equal size.
    x = torch.randn(2, 64, bev[0] // 32 * 8, bev[1] // 32 * 8, generator=torch.Generator().manual_seed(2))
    feats = backbone(x)
    our_feats = our_backbone(x)
    assert len(feats) == len(our_feats) == 3
    for a, b in zip(feats, our_feats):
        torch.testing.assert_close(b, a, **TOL)
    expected = neck(feats)
    got = our_neck(feats)
    assert len(expected) == len(got) == 1
    torch.testing.assert_close(got[0], expected[0], **TOL)


@pytest.fixture(scope="module")
def center_heads(models):
    """mmdet3d's CenterHead as MVXTwoStageDetector builds it (train_cfg / test_cfg `pts` merged in), and ours
    from the same dict holding its weights."""
    model = models["centerpoint"]
    cfg = dict(model["pts_bbox_head"], train_cfg=model["train_cfg"]["pts"], test_cfg=model["test_cfg"]["pts"])
    return pair(cfg)


def head_input(seed=3):
    return torch.randn(2, 384, CENTERPOINT_BEV[0] // 4, CENTERPOINT_BEV[1] // 4,
                       generator=torch.Generator().manual_seed(seed))


def test_center_head_forward_with_velocity(center_heads):
    theirs, ours = center_heads
    theirs.eval(), ours.eval()
    x = head_input()
    expected = theirs([x])  # tuple over tasks of [dict] (one feature level)
    got = ours([x])
    assert len(got) == len(expected) == 6
    for task, (mm_task, our_task) in enumerate(zip(expected, got)):
        our_task = our_task[0] if isinstance(our_task, (list, tuple)) else our_task
        assert set(our_task) == set(mm_task[0]) == {"reg", "height", "dim", "rot", "vel", "heatmap"}
        for key, value in mm_task[0].items():
            torch.testing.assert_close(our_task[key], value, **TOL, msg=f"task {task} {key}")


def test_center_head_loss(center_heads, vod_example):
    theirs, ours = center_heads
    theirs.train(), ours.train()
    x = head_input(4)
    batch = mmdet3d_batch(vod_frame_paths(vod_example)[:2], VOD_POINT_DIMS, VOD_RANGE, VOD_CLASSES,
                          VOD_TO_NUSCENES, box_dim=9)
    gt = [s.gt_instances_3d for s in batch["data_samples"]]
    assert sum(len(g) for g in gt) > 5
    expected = theirs.loss_by_feat(theirs([x]), copy.deepcopy(gt))
    got = ours.loss_by_feat(ours([x]), copy.deepcopy(gt))
    assert set(got) == set(expected)
    for key, value in expected.items():
        torch.testing.assert_close(got[key], value, **TOL, msg=key)
    assert any(float(expected[f"task{t}.loss_bbox"]) > 0 for t in range(6))


def test_center_head_decoded_boxes(center_heads):
    from mmdet3d.structures import LiDARInstance3DBoxes

    theirs, ours = center_heads
    theirs.eval(), ours.eval()
    x = head_input(5)
    metas = [dict(box_type_3d=LiDARInstance3DBoxes) for _ in range(2)]
    with torch.no_grad():
        expected = theirs.predict_by_feat(theirs([x]), metas)
        got = ours.predict_by_feat(ours([x]), metas)
    compared = sum(assert_same_detections(e, g, box_columns=9) for e, g in zip(expected, got))
    assert compared > 50  # random maps give many well-separated scores
