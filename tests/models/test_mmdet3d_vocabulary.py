"""mmdet3d 1.4's shipped CenterPoint-Pillar and PointPillars configs build with this plugin's components,
their state dicts have mmdet3d's layout (strict loading), velocity works, and nested parts are ours even
inside another package's default scope."""
import copy
import math

import pytest
import torch
from mmengine.registry import MODELS as ROOT_MODELS
from mmengine.registry import DefaultScope, Registry
from mmengine.structures import InstanceData

from rgd3d_plugin.models.heads import CenterHead, CenterPointBBoxCoder, SeparateHead
from rgd3d_plugin.models.losses import GaussianFocalLoss, L1Loss
from rgd3d_plugin.registry import MODELS
from rgd3d_plugin.structures import Det3DDataSample
from tests import REPO_ROOT
from tests.models.mmdet3d_argument_effects import EFFECTS
from tests.models.mmdet3d_configs import (
    POINTPILLARS_PARTS,
    center_head_layout,
    centerpoint_pillar,
    detector_layout,
    pfn_layout,
    second_fpn_layout,
    second_layout,
)


def shapes(module):
    return {k: tuple(v.shape) for k, v in module.state_dict().items()}


@pytest.fixture(scope="module")
def centerpoint():
    torch.manual_seed(0)
    return MODELS.build(centerpoint_pillar())


def test_centerpoint_pillar_config_builds_with_mmdet3d_state_dict_layout(centerpoint):
    assert shapes(centerpoint) == detector_layout(centerpoint_pillar())
    head = centerpoint.pts_bbox_head
    assert isinstance(head.loss_cls, GaussianFocalLoss) and isinstance(head.loss_bbox, L1Loss)
    assert all(isinstance(h, SeparateHead) for h in head.task_heads)
    assert head.with_velocity and head.code_size == 10 and head.test_cfg.nms_type == "rotate"


@pytest.mark.slow
def test_mmdet3d_weights_load_strictly_and_predict(centerpoint):
    gen = torch.Generator().manual_seed(1)
    weights = {k: (torch.randint(0, 5, v, generator=gen) if k.endswith("num_batches_tracked")
                   else torch.rand(v, generator=gen) + 0.5 if k.endswith("running_var")
                   else torch.randn(v, generator=gen) * 0.1)
               for k, v in detector_layout(centerpoint_pillar()).items()}
    model = copy.deepcopy(centerpoint)
    model.load_state_dict(weights, strict=True)
    model.eval()
    points = torch.cat([torch.rand(300, 3, generator=gen) * 40 - 20, torch.rand(300, 2, generator=gen)], 1)
    maps = []
    model.pts_bbox_head.register_forward_hook(lambda module, args, out: maps.append(out))
    with torch.no_grad():
        (sample,) = model(**model.data_preprocessor(dict(inputs=dict(points=[points]),
                                                         data_samples=[Det3DDataSample()])), mode="predict")
    pred = sample.pred_instances_3d
    assert pred.bboxes_3d.shape[1] == 9 and pred.bboxes_3d.shape[0] == pred.scores_3d.shape[0] > 0
    (task_maps,) = maps
    head_cfg = centerpoint_pillar()["pts_bbox_head"]
    errors = decoding_errors(pred, task_maps, head_cfg)
    # The head decodes in float32: a centre (|x| < 62 m) is a cell index times 0.8 m plus a 51.2 m offset, a
    # few roundings of 4e-6 m each (measured: 6.6e-6 m); a size (< 2 m) is one exp, a yaw one atan2, each a
    # few ulp (measured: 6e-8 m, 1.2e-7 rad); the velocity is copied. A box decoded one cell off is 0.8 m off.
    assert errors["centre"] <= 2e-5 and errors["size"] <= 1e-6 and errors["yaw"] <= 1e-6, errors
    assert errors["velocity"] == 0, errors
    # The comparison can fail: reading the two channels of reg, rot or vel the other way round (x for y, sine
    # for cosine) puts the errors far beyond those bounds.
    for branch, name, bound in (("reg", "centre", 1e-2), ("rot", "yaw", 1e-2), ("vel", "velocity", 1e-2)):
        swapped = [dict(m, **{branch: m[branch].flip(1)}) for m in task_maps]
        assert decoding_errors(pred, swapped, head_cfg)[name] > bound, branch


def decoding_errors(pred, task_maps, head_cfg):
    """Each predicted box against the box decoded in float64, from its definition, at the heatmap cell of its
    class whose score it carries (the nearest box among cells of an equal score): centre (x, y) = (cell +
    reg) * out_size_factor * voxel_size + pc_range, z = height - dz / 2 (boxes are bottom-centred),
    (dx, dy, dz) = exp(dim), yaw = atan2(rot_sin, rot_cos) in [-pi, pi), (vx, vy) = vel at the cell.

    Returns:
        The largest error of the centres (m), sizes (m), yaws (rad) and velocities (m/s) over the boxes.
    """
    coder = head_cfg["bbox_coder"]
    cell = [coder["out_size_factor"] * v for v in coder["voxel_size"]]
    owners = [(t, c) for t, task in enumerate(head_cfg["tasks"]) for c in range(task["num_class"])]
    maps = [{k: v[0].double() for k, v in task.items()} for task in task_maps]
    scores = [m["heatmap"].sigmoid() for m in maps]
    worst = dict(centre=0.0, size=0.0, yaw=0.0, velocity=0.0)
    for box, score, label in zip(pred.bboxes_3d.double(), pred.scores_3d.double(), pred.labels_3d.tolist()):
        t, c = owners[label]
        m = maps[t]
        ys, xs = torch.nonzero((scores[t][c] - score).abs() <= 1e-6, as_tuple=True)
        assert len(ys), f"no cell of class {label} scores {float(score)}"
        reg, hei, dim, rot, vel = (m[k][:, ys, xs] for k in ("reg", "height", "dim", "rot", "vel"))
        size = dim.exp()
        want = torch.stack([(xs + reg[0]) * cell[0] + coder["pc_range"][0],
                            (ys + reg[1]) * cell[1] + coder["pc_range"][1], hei[0] - size[2] / 2, *size,
                            torch.remainder(torch.atan2(rot[0], rot[1]) + math.pi, 2 * math.pi) - math.pi,
                            *vel], dim=1)
        best = int((want - box).abs().amax(dim=1).argmin())
        err = (want[best] - box).abs()
        for name, cols in (("centre", slice(0, 3)), ("size", slice(3, 6)), ("yaw", slice(6, 7)),
                           ("velocity", slice(7, 9))):
            worst[name] = max(worst[name], float(err[cols].max()))
    return worst


@pytest.mark.parametrize("nms_type", ["circle", pytest.param("rotate", marks=pytest.mark.slow)])
def test_head_with_velocity_trains_on_box_objects_and_returns_the_metas_box_type(nms_type):
    class LiDARBoxes:  # stands in for mmdet3d's LiDARInstance3DBoxes: a bottom-centre tensor and box_dim
        def __init__(self, tensor, box_dim=7):
            self.tensor, self.box_dim = tensor, box_dim

        def __len__(self):
            return self.tensor.shape[0]

        def __getitem__(self, item):
            return LiDARBoxes(self.tensor[item], self.box_dim)

    cfg = centerpoint_pillar(nms_type)
    head_cfg = dict(cfg["pts_bbox_head"], train_cfg=cfg["train_cfg"]["pts"], test_cfg=cfg["test_cfg"]["pts"],
                    in_channels=8, share_conv_channel=8, separate_head=dict(type="SeparateHead", final_kernel=3,
                                                                             head_conv=8))
    torch.manual_seed(0)
    head = MODELS.build(head_cfg)
    car = [3.0, 1.0, -1.0, 4.0, 1.8, 1.5, 0.3, 2.0, -1.0]
    walker = [-8.0, 5.0, -1.0, 0.6, 0.6, 1.7, 1.0, float("nan"), float("nan")]  # unknown velocity
    gt = InstanceData(bboxes_3d=LiDARBoxes(torch.tensor([car, walker]), 9), labels_3d=torch.tensor([0, 8]))
    x = torch.randn(1, 8, 128, 128)
    losses = head.loss_by_feat(head(x), [gt])
    assert all(torch.isfinite(v) for v in losses.values()) and len(losses) == 12
    tgt = head.get_targets([gt], torch.device("cpu"))
    assert tgt[0].anno_box[0, 0, 8:].tolist() == [2.0, -1.0] and tgt[5].anno_box[0, 0, 8:].isnan().all()
    head.eval()
    with torch.no_grad():
        (res,) = head.predict_by_feat(head(x), [dict(box_type_3d=LiDARBoxes)])
    assert isinstance(res.bboxes_3d, LiDARBoxes) and res.bboxes_3d.box_dim == 9
    assert res.bboxes_3d.tensor.shape == (res.scores_3d.shape[0], 9)
    (plain,) = head.predict_by_feat(head(x), [dict()])
    assert isinstance(plain.bboxes_3d, torch.Tensor)


def test_velocity_loss_uses_the_last_two_code_weights():
    cfg = centerpoint_pillar()
    head_cfg = dict(cfg["pts_bbox_head"], train_cfg=cfg["train_cfg"]["pts"], in_channels=8, share_conv_channel=8,
                    tasks=cfg["pts_bbox_head"]["tasks"][:1])
    torch.manual_seed(0)
    head = MODELS.build(head_cfg)
    gt = [InstanceData(bboxes_3d=torch.tensor([[3.1, 1.1, -1.0, 4.0, 1.8, 1.5, 0.0, 2.0, -1.0]]),
                       labels_3d=torch.tensor([0]))]
    tgt = head.get_targets(gt, torch.device("cpu"))[0]
    y, x = divmod(int(tgt.ind[0, 0]), 128)
    preds = [{k: torch.zeros(1, c, 128, 128) for k, c in dict(reg=2, height=1, dim=3, rot=2, vel=2, heatmap=1).items()}]
    for name, sl in (("reg", slice(0, 2)), ("height", slice(2, 3)), ("dim", slice(3, 6)), ("rot", slice(6, 8))):
        preds[0][name][0, :, y, x] = tgt.anno_box[0, 0, sl]
    loss = head.loss_by_feat(preds, gt)["task0.loss_bbox"].item()
    assert loss == pytest.approx(0.25 * 0.2 * (2.0 + 1.0) / (1 + 1e-4), rel=1e-5)  # only the velocity is off


def test_pointpillars_parts_build_with_mmdet3d_layout():
    torch.manual_seed(0)
    parts = {k: MODELS.build(v) for k, v in POINTPILLARS_PARTS.items()}
    assert shapes(parts["voxel_encoder"]) == pfn_layout(POINTPILLARS_PARTS["voxel_encoder"])
    assert shapes(parts["backbone"]) == second_layout(POINTPILLARS_PARTS["backbone"])
    assert shapes(parts["neck"]) == second_fpn_layout(POINTPILLARS_PARTS["neck"])
    assert shapes(parts["middle_encoder"]) == {}
    assert parts["data_preprocessor"].voxel_layer.max_voxels == (16000, 40000)


def test_separate_head_and_center_head_layouts_for_our_configs():
    from mmengine.config import Config
    cfg = Config.fromfile(str(REPO_ROOT / "configs/_base_/models/rgd3d_tj4d.py"))
    head_cfg = cfg.model.pts_bbox_head.to_dict()
    head = MODELS.build(dict(head_cfg, train_cfg=cfg.model.train_cfg.pts, test_cfg=cfg.model.test_cfg.pts))
    assert shapes(head) == center_head_layout(head_cfg)


class _Decoy:
    def __init__(self, *args, **kwargs):
        raise AssertionError("built a decoy from the other scope")


@pytest.fixture(scope="module")
def decoy_scope():
    """A package scope whose MODELS and TASK_UTILS register decoys under our component names, as mmdet3d's
    registries hold its own SeparateHead, coder and losses."""
    from mmengine.registry import TASK_UTILS as ROOT_TASK_UTILS
    scope = "rgd3d_test_decoy"
    models = Registry("model", parent=ROOT_MODELS, scope=scope)
    utils = Registry("task util", parent=ROOT_TASK_UTILS, scope=scope)
    for name in ("SeparateHead", "GaussianFocalLoss", "L1Loss", "Det3DDataPreprocessor", "PillarFeatureNet",
                 "PointPillarsScatter", "SECOND", "SECONDFPN", "CenterHead"):
        models.register_module(name=name, module=type(name, (_Decoy,), {}))
    utils.register_module(name="CenterPointBBoxCoder", module=type("CenterPointBBoxCoder", (_Decoy,), {}))
    return scope


def test_nested_parts_are_ours_inside_another_default_scope(decoy_scope):
    cfg = centerpoint_pillar("circle")
    for part in ("data_preprocessor", "pts_voxel_encoder", "pts_middle_encoder", "pts_backbone", "pts_neck"):
        cfg[part]["type"] = cfg[part]["type"].split(".")[-1]  # unprefixed: resolved in the current scope
    head = cfg["pts_bbox_head"]
    head["bbox_coder"]["type"] = "CenterPointBBoxCoder"
    head["separate_head"]["type"] = "SeparateHead"
    with DefaultScope.overwrite_default_scope(decoy_scope):
        model = ROOT_MODELS.build(cfg)  # the top-level type keeps its rgd3d_plugin. prefix
        assert DefaultScope.get_current_instance().scope_name == decoy_scope
    assert isinstance(model.pts_bbox_head.bbox_coder, CenterPointBBoxCoder)
    assert isinstance(model.pts_bbox_head, CenterHead)
    with DefaultScope.overwrite_default_scope(decoy_scope):
        with pytest.raises(AssertionError, match="decoy"):
            ROOT_MODELS.build(dict(type="SeparateHead", in_channels=4, heads=dict(reg=(2, 2))))
        # An explicit scope other than mmdet / mmdet3d is honoured as written.
        with pytest.raises(AssertionError, match="decoy"):
            MODELS.build(dict(centerpoint_pillar()["pts_bbox_head"],
                              loss_cls=dict(type=f"{decoy_scope}.GaussianFocalLoss")))


def test_mmdet_loss_names_build_ours_without_mmdet():
    assert isinstance(MODELS.build(dict(type="CenterHead", tasks=[dict(num_class=1, class_names=["Car"])],
                                        bbox_coder=dict(type="mmdet3d.CenterPointBBoxCoder", pc_range=[0, 0],
                                                        out_size_factor=1, voxel_size=[1, 1], code_size=7),
                                        loss_cls=dict(type="mmdet.GaussianFocalLoss"))).loss_cls,
                      GaussianFocalLoss)
    with pytest.raises(ValueError, match=r"loss_cls: no scope tried provides the type 'mmdet.FocalLoss' .*"
                                         r"scopes tried: rgd3d_plugin, mmdet"):
        MODELS.build(dict(type="CenterHead", tasks=[dict(num_class=1, class_names=["Car"])],
                          bbox_coder=dict(type="CenterPointBBoxCoder", pc_range=[0, 0], out_size_factor=1,
                                          voxel_size=[1, 1], code_size=7), loss_cls=dict(type="mmdet.FocalLoss")))


MMDET3D_DEFAULTS = [
    ("SECOND", dict(in_channels=128, out_channels=[128, 128, 256], layer_nums=[3, 5, 5], layer_strides=[2, 2, 2],
                    norm_cfg=dict(type="BN", eps=1e-3, momentum=0.01), conv_cfg=dict(type="Conv2d", bias=False),
                    init_cfg=None, pretrained=None)),
    ("SECONDFPN", dict(in_channels=[128, 128, 256], out_channels=[256, 256, 256], upsample_strides=[1, 2, 4],
                       norm_cfg=dict(type="BN", eps=1e-3, momentum=0.01), upsample_cfg=dict(type="deconv", bias=False),
                       conv_cfg=dict(type="Conv2d", bias=False), use_conv_for_no_stride=False,
                       init_cfg=[dict(type="Kaiming", layer="ConvTranspose2d"),
                                 dict(type="Constant", layer="NaiveSyncBatchNorm2d", val=1.0)])),
    ("SeparateHead", dict(in_channels=64, heads=dict(reg=(2, 2), heatmap=(1, 2)), head_conv=64, final_kernel=1,
                          init_bias=-2.19, conv_cfg=dict(type="Conv2d"), norm_cfg=dict(type="BN2d"), bias="auto",
                          init_cfg=None, num_cls=1)),
    ("PillarFeatureNet", dict(in_channels=4, feat_channels=(64,), with_distance=False, with_cluster_center=True,
                              with_voxel_center=True, voxel_size=(0.2, 0.2, 4),
                              point_cloud_range=(0, -40, -3, 70.4, 40, 1),
                              norm_cfg=dict(type="BN1d", eps=1e-3, momentum=0.01), mode="max", legacy=True)),
    ("PointPillarsScatter", dict(in_channels=64, output_shape=[496, 432])),
    ("Voxelization", dict(voxel_size=[0.2, 0.2, 4], point_cloud_range=[0, -40, -3, 70.4, 40, 1], max_num_points=32,
                          max_voxels=20000, deterministic=True)),
    ("Det3DDataPreprocessor", dict(voxel=False, voxel_type="hard", voxel_layer=None, batch_first=True,
                                   max_voxels=None, mean=None, std=None, pad_size_divisor=1, pad_value=0,
                                   pad_mask=False, mask_pad_value=0, pad_seg=False, seg_pad_value=255,
                                   bgr_to_rgb=False, rgb_to_bgr=False, boxtype2tensor=True, non_blocking=False,
                                   batch_augments=None)),
    ("GaussianFocalLoss", dict(alpha=2.0, gamma=4.0, reduction="mean", loss_weight=1.0, pos_weight=1.0,
                               neg_weight=1.0)),
    ("L1Loss", dict(reduction="mean", loss_weight=1.0)),
]


@pytest.mark.parametrize("name, kwargs", MMDET3D_DEFAULTS, ids=[n for n, _ in MMDET3D_DEFAULTS])
def test_every_mmdet3d_argument_is_accepted_at_its_default(name, kwargs):
    torch.manual_seed(0)
    EFFECTS[name](MODELS.build(dict(type=name, **kwargs)), kwargs)


# One change at a time away from mmdet3d's defaults (where most equal the plugin's own, so an ignored argument
# would pass the test above): the component built with it shows it, and the one built at the defaults fails
# the same check, so each check can fail.
OFF_DEFAULT = [
    ("SECOND", dict(in_channels=64)), ("SECOND", dict(out_channels=[64, 128, 128])),
    ("SECOND", dict(layer_nums=[1, 2, 3])), ("SECOND", dict(layer_strides=[1, 2, 2])),
    ("SECOND", dict(norm_cfg=dict(type="BN", eps=1e-4, momentum=0.1))),
    ("SECOND", dict(conv_cfg=dict(type="Conv2d", bias=True))),
    ("SECOND", dict(init_cfg=dict(type="Constant", layer="Conv2d", val=0.25))),
    ("SECONDFPN", dict(in_channels=[128, 64, 256])), ("SECONDFPN", dict(out_channels=[64, 128, 32])),
    ("SECONDFPN", dict(upsample_strides=[1, 2, 3])),
    ("SECONDFPN", dict(upsample_strides=[0.5, 1, 2], conv_cfg=dict(type="Conv2d", bias=True))),
    ("SECONDFPN", dict(norm_cfg=dict(type="BN", eps=1e-4, momentum=0.1))),
    ("SECONDFPN", dict(upsample_cfg=dict(type="deconv", bias=True))), ("SECONDFPN", dict(use_conv_for_no_stride=True)),
    ("SECONDFPN", dict(init_cfg=dict(type="Constant", layer="ConvTranspose2d", val=0.5))),
    ("SeparateHead", dict(in_channels=32)), ("SeparateHead", dict(heads=dict(reg=(2, 3), heatmap=(3, 2)), num_cls=3)),
    ("SeparateHead", dict(head_conv=16)), ("SeparateHead", dict(final_kernel=3)),
    ("SeparateHead", dict(init_bias=-4.6)),
    ("SeparateHead", dict(norm_cfg=dict(type="BN2d", eps=1e-3, momentum=0.05))), ("SeparateHead", dict(bias=True)),
    ("SeparateHead", dict(init_cfg=dict(type="Constant", layer="Conv2d", val=0.1))),
    ("PillarFeatureNet", dict(in_channels=5)), ("PillarFeatureNet", dict(feat_channels=(16, 32))),
    ("PillarFeatureNet", dict(with_distance=True)), ("PillarFeatureNet", dict(with_cluster_center=False)),
    ("PillarFeatureNet", dict(with_voxel_center=False)), ("PillarFeatureNet", dict(voxel_size=(0.5, 0.25, 8))),
    ("PillarFeatureNet", dict(point_cloud_range=(-10, -20, -5, 60.4, 60, 3))),
    ("PillarFeatureNet", dict(norm_cfg=dict(type="BN1d", eps=1e-4, momentum=0.1))),
    ("PillarFeatureNet", dict(mode="avg")), ("PillarFeatureNet", dict(legacy=False)),
    ("PointPillarsScatter", dict(in_channels=8)), ("PointPillarsScatter", dict(output_shape=[200, 176])),
    ("Voxelization", dict(voxel_size=[0.2, 0.1, 4])),
    ("Voxelization", dict(point_cloud_range=[-10, -40, -3, 60.4, 40, 1])),
    ("Voxelization", dict(max_num_points=5)), ("Voxelization", dict(max_voxels=(1000, 3000))),
    ("Det3DDataPreprocessor", dict(voxel=True, voxel_layer=dict(
        voxel_size=[1.0, 1.0, 4.0], point_cloud_range=[0.0, 0.0, -2.0, 4.0, 4.0, 2.0], max_num_points=5,
        max_voxels=100))),
    ("Det3DDataPreprocessor", dict(non_blocking=True)),
    ("GaussianFocalLoss", dict(alpha=3.0)), ("GaussianFocalLoss", dict(gamma=2.0)),
    ("GaussianFocalLoss", dict(reduction="sum")), ("GaussianFocalLoss", dict(loss_weight=2.0)),
    ("GaussianFocalLoss", dict(pos_weight=0.5)), ("GaussianFocalLoss", dict(neg_weight=3.0)),
    ("L1Loss", dict(reduction="sum")), ("L1Loss", dict(loss_weight=0.25)),
]


@pytest.mark.parametrize("name, change", OFF_DEFAULT,
                         ids=[f"{n}-{'-'.join(c)}" for n, c in OFF_DEFAULT])
def test_every_mmdet3d_argument_takes_effect_off_its_default(name, change):
    defaults = dict(MMDET3D_DEFAULTS)[name]
    kwargs = dict(defaults, **change)
    torch.manual_seed(0)
    EFFECTS[name](MODELS.build(dict(type=name, **kwargs)), kwargs)
    with pytest.raises(AssertionError):
        EFFECTS[name](MODELS.build(dict(type=name, **defaults)), kwargs)


def test_center_head_and_coder_take_mmdet3d_arguments():
    head = CenterHead(in_channels=[128], tasks=[dict(num_class=1, class_names=["car"])],
                      bbox_coder=dict(type="CenterPointBBoxCoder", pc_range=[0, 0], out_size_factor=4,
                                      voxel_size=[0.2, 0.2], post_center_range=None, max_num=100,
                                      score_threshold=None, code_size=9),
                      common_heads=dict(reg=(2, 2), height=(1, 2), dim=(3, 2), rot=(2, 2), vel=(2, 2)),
                      share_conv_channel=64, num_heatmap_convs=2, conv_cfg=dict(type="Conv2d"),
                      norm_cfg=dict(type="BN2d"), bias="auto", norm_bbox=True, init_cfg=None)
    assert head.shared_conv.conv.bias is None and head.bbox_coder.code_size == 9


REFUSED = [
    ("SECOND", dict(pretrained="second.pth"), "SECOND: pretrained='second.pth' is not supported, only None"),
    ("SECOND", dict(norm_cfg=dict(type="BN1d")), "norm_cfg type 'BN1d' normalises 1D features"),
    ("SECOND", dict(conv_cfg=dict(type="DCNv2")), r"conv_cfg type must be one of \('Conv2d', 'Conv'\), got 'DCNv2'"),
    ("SECOND", dict(norm_cfg=dict(type="GN", num_groups=8)), "norm_cfg type must be one of"),
    ("SECONDFPN", dict(upsample_cfg=dict(type="bilinear")), "upsample_cfg type must be one of"),
    ("SECONDFPN", dict(upsample_cfg=dict(type="deconv", bias=False, output_padding=1)),
     r"upsample_cfg has unknown keys \['output_padding'\]"),
    ("SeparateHead", dict(heads=dict(reg=(2, 2)), in_channels=4, conv_cfg=dict(type="Conv2d", bias=True)),
     "conv_cfg sets bias=True but the layer already sets bias=False"),
    ("SeparateHead", dict(heads=dict(heatmap=(2, 2)), in_channels=4, num_cls=3), "num_cls=3 disagrees"),
    ("SeparateHead", dict(heads=dict(forward=(2, 2)), in_channels=4), "'forward' can not name a submodule"),
    ("PillarFeatureNet", dict(norm_cfg=dict(type="BN2d")), "norm_cfg type 'BN2d' normalises 2D features"),
    ("Voxelization", dict(voxel_size=[1, 1, 1], point_cloud_range=[0, 0, 0, 4, 4, 4], max_num_points=5,
                          deterministic=False), "Voxelization: deterministic=False is not supported, only True"),
    ("Voxelization", dict(voxel_size=[1, 1, 1], point_cloud_range=[0, 0, 0, 4, 4, 4], max_num_points=5,
                          grid_shape=[4, 4, 4]), "Voxelization: grid_shape=\\[4, 4, 4\\] is not supported"),
    ("Det3DDataPreprocessor", dict(mean=[123.7, 116.3, 103.5]), "mean=.* is not supported, only None; this "
                                                                  "preprocessor handles no images"),
    ("Det3DDataPreprocessor", dict(voxel_type="dynamic"), "voxel_type='dynamic' is not supported, only 'hard'"),
    ("Det3DDataPreprocessor", dict(boxtype2tensor=False), "boxtype2tensor=False is not supported, only True"),
    ("Det3DDataPreprocessor", dict(voxel=True, voxel_layer=dict(type="Voxelization", voxel_size=[1, 1, 1])),
     "voxel_layer holds Voxelization's arguments, not a type"),
    ("CenterHead", dict(tasks=[dict(num_class=1, class_names=["car"])], common_heads=dict(
        reg=(2, 2), height=(1, 2), dim=(3, 2), rot=(2, 2), iou=(1, 2)),
        bbox_coder=dict(type="CenterPointBBoxCoder", pc_range=[0, 0], out_size_factor=1, voxel_size=[1, 1])),
     "common_heads: unknown branch 'iou'"),
]


@pytest.mark.parametrize("name, kwargs, message", REFUSED, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(REFUSED)])
def test_unsupported_mmdet3d_values_are_refused_by_name(name, kwargs, message):
    with pytest.raises(ValueError, match=message):
        MODELS.build(dict(type=name, **kwargs))


def test_detector_refuses_a_camera_branch_and_unknown_cfg_keys():
    for key, value in (("img_backbone", dict(type="ResNet")), ("pts_fusion_layer", dict(type="PointFusion"))):
        with pytest.raises(ValueError, match=f"RadarGaussianDet3D: {key}=.* is not supported, only None"):
            MODELS.build(dict(centerpoint_pillar(), **{key: value}))
    with pytest.raises(ValueError, match=r"train_cfg has unknown key\(s\) \['img'\]"):
        MODELS.build(dict(centerpoint_pillar(), train_cfg=dict(pts=centerpoint_pillar()["train_cfg"]["pts"], img={})))
    with pytest.raises(TypeError, match="unexpected keyword argument 'pts_voxel_layer'"):
        MODELS.build(dict(centerpoint_pillar(), pts_voxel_layer=dict(max_num_points=20)))


def test_encoder_range_and_shape_must_match_the_scatter():
    pcr = [0, -25.6, -3, 51.2, 25.6, 2]
    cfg = dict(type="RadarGaussianDet3D", pts_backbone=dict(type="SECOND", in_channels=8, out_channels=[8],
                                                            layer_nums=[1], layer_strides=[2]),
               pts_voxel_encoder=dict(type="PointGaussianEncoder", in_channels=7, out_channels=8, pc_range=pcr,
                                      output_shape=[320, 320]),
               pts_middle_encoder=dict(type="GaussianSplatScatter", in_channels=8, output_shape=[320, 320],
                                       point_cloud_range=pcr),
               pts_bbox_head=dict(type="CenterHead", in_channels=8, tasks=[dict(num_class=1, class_names=["Car"])],
                                  bbox_coder=dict(type="CenterPointBBoxCoder", pc_range=pcr[:2], out_size_factor=2,
                                                  voxel_size=[0.16, 0.16], code_size=7)))
    MODELS.build(cfg)
    bad = copy.deepcopy(cfg)
    bad["pts_middle_encoder"]["output_shape"] = [160, 160]
    with pytest.raises(ValueError, match=r"pts_voxel_encoder.output_shape = \[320, 320\] disagrees with "
                                         r"pts_middle_encoder.output_shape = \[160, 160\]"):
        MODELS.build(bad)
    bad = copy.deepcopy(cfg)
    bad["pts_voxel_encoder"]["pc_range"] = [0, -40, -3, 70, 40, 2]
    with pytest.raises(ValueError, match="pts_voxel_encoder.point_cloud_range = .* disagrees"):
        MODELS.build(bad)
