"""CenterHead's train_cfg / test_cfg: each honoured key changes the output as mmdet3d's meaning says, and
unknown or do-nothing-only keys are refused by name. Hand-built head maps whose decoded boxes are known."""
import dataclasses
import math

import pytest
import torch

from rgd3d_plugin.models.heads import CenterHead
from rgd3d_plugin.models.heads.head_cfg import HeadTestCfg, HeadTrainCfg

GRID = 20  # 1 m cells from (0, 0): a peak at cell (i, j) decodes to the box centre (i, j)
TASKS = [dict(num_class=1, class_names=["Car"]), dict(num_class=1, class_names=["Pedestrian"])]
CODER = dict(type="CenterPointBBoxCoder", pc_range=[0.0, 0.0], out_size_factor=1, voxel_size=[1.0, 1.0],
             max_num=30, score_threshold=0.01, code_size=7)
TEST_CFG = dict(nms_type="circle", min_radius=[1.0, 1.0], post_max_size=10)
TRAIN_CFG = dict(grid_size=[GRID, GRID, 1], voxel_size=[1.0, 1.0, 4.0], out_size_factor=1,
                 point_cloud_range=[0.0, 0.0, -3.0, 20.0, 20.0, 1.0], gaussian_overlap=0.1, min_radius=2, max_objs=4)


def head(test_cfg=None, train_cfg=None, **kw):
    return CenterHead(in_channels=4, tasks=TASKS, bbox_coder=dict(CODER, **kw.pop("coder", {})),
                      test_cfg=dict(TEST_CFG, **(test_cfg or {})), train_cfg=train_cfg, **kw)


def maps(peaks_per_task):
    """Head outputs for one frame: each peak (i, j, score, dx, dy, yaw); reg 0, height 0, background -20."""
    preds = []
    for peaks in peaks_per_task:
        heat = torch.full((1, 1, GRID, GRID), -20.0)
        dim = torch.zeros(1, 3, GRID, GRID)
        rot = torch.zeros(1, 2, GRID, GRID)
        rot[:, 1] = 1.0
        for i, j, score, dx, dy, yaw in peaks:
            heat[0, 0, j, i] = math.log(score / (1 - score))
            dim[0, :, j, i] = torch.tensor([dx, dy, 1.0]).log()
            rot[0, :, j, i] = torch.tensor([math.sin(yaw), math.cos(yaw)])
        preds.append(dict(reg=torch.zeros(1, 2, GRID, GRID), height=torch.zeros(1, 1, GRID, GRID), dim=dim,
                          rot=rot, heatmap=heat))
    return preds


def centres(h, peaks_per_task):
    (res,) = h.predict_by_feat(maps(peaks_per_task))
    return sorted((round(x), round(y)) for x, y in res.bboxes_3d[:, :2].tolist())


FAR = [[(2, 2, 0.9, 1, 1, 0.0), (10, 2, 0.8, 1, 1, 0.0), (2, 10, 0.5, 1, 1, 0.0), (10, 10, 0.3, 1, 1, 0.0)], []]


def test_the_checked_configs_are_frozen_values_with_the_defaults_filled():
    checked = head(train_cfg=TRAIN_CFG)
    assert checked.test_cfg == HeadTestCfg(nms_type="circle", post_max_size=10, pre_max_size=None,
                                           score_threshold=0.0, post_center_limit_range=None, min_radius=(1.0, 1.0),
                                           nms_thr=None)
    assert checked.train_cfg == HeadTrainCfg(grid_size=(GRID, GRID, 1), voxel_size=(1.0, 1.0, 4.0), out_size_factor=1,
                                             point_cloud_range=(0.0, 0.0, -3.0, 20.0, 20.0, 1.0),
                                             gaussian_overlap=0.1, min_radius=2, max_objs=4, dense_reg=1,
                                             code_weights=(1.0,) * 8)
    with pytest.raises(dataclasses.FrozenInstanceError):
        checked.test_cfg.score_threshold = 0.5
    rotate = CenterHead(in_channels=4, tasks=TASKS, bbox_coder=CODER,
                        test_cfg=dict(nms_type="rotate", nms_thr=0.2, post_max_size=10)).test_cfg
    assert (rotate.nms_type, rotate.nms_thr, rotate.min_radius) == ("rotate", 0.2, None)


def test_score_threshold_keeps_scores_at_or_above_it():
    assert centres(head(), FAR) == [(2, 2), (2, 10), (10, 2), (10, 10)]
    assert centres(head(dict(score_threshold=0.6)), FAR) == [(2, 2), (10, 2)]
    assert centres(head(dict(score_threshold=0.5)), FAR) == [(2, 2), (2, 10), (10, 2)]  # sigmoid(0) = 0.5, kept


def test_post_max_size_keeps_the_best_after_nms():
    assert centres(head(dict(post_max_size=2)), FAR) == [(2, 2), (10, 2)]


# A (0.9) and B (0.8) are 1 m apart, C (0.5) is far: circle NMS with min_radius 2 m^2 drops B.
NEAR = [[(2, 2, 0.9, 1, 1, 0.0), (3, 2, 0.8, 1, 1, 0.0), (12, 12, 0.5, 1, 1, 0.0)], []]


def test_pre_max_size_caps_the_candidates_before_nms():
    cfg = dict(min_radius=[2.0, 1.0])
    assert centres(head(cfg), NEAR) == [(2, 2), (12, 12)]
    assert centres(head(dict(cfg, pre_max_size=2)), NEAR) == [(2, 2)]  # C never reaches the NMS
    assert centres(head(dict(cfg, pre_max_size=3)), NEAR) == [(2, 2), (12, 12)]


def test_min_radius_is_a_squared_distance_per_task():
    assert centres(head(dict(min_radius=[0.99, 1.0])), NEAR) == [(2, 2), (3, 2), (12, 12)]
    assert centres(head(dict(min_radius=[1.0, 1.0])), NEAR) == [(2, 2), (12, 12)]  # d^2 = 1 <= 1
    # The Pedestrian task's radius does not act on the Car task.
    assert centres(head(dict(min_radius=[0.99, 100.0])), NEAR) == [(2, 2), (3, 2), (12, 12)]


def test_post_center_limit_range_filters_after_nms():
    cfg = dict(min_radius=[2.0, 1.0])
    inside_a = [-1, -1, -5, 20, 20, 5]
    assert centres(head(dict(cfg, post_center_limit_range=inside_a)), NEAR) == [(2, 2), (12, 12)]
    # Excluding A (x = 2) does not bring back B, which A suppressed in the NMS before the range filter.
    without_a = [2.5, -1, -5, 20, 20, 5]
    assert centres(head(dict(cfg, post_center_limit_range=without_a)), NEAR) == [(12, 12)]


# Two thin boxes side by side, centres 1 m apart, disjoint: circle NMS merges them, rotated NMS does not.
SIDE_BY_SIDE = [[(5, 5, 0.9, 4, 0.8, 0.0), (5, 6, 0.8, 4, 0.8, 0.0)], []]


def test_nms_type_selects_circle_or_rotated_nms():
    assert centres(head(dict(min_radius=[2.0, 1.0])), SIDE_BY_SIDE) == [(5, 5)]
    assert centres(head(dict(nms_type="rotate", nms_thr=0.1)), SIDE_BY_SIDE) == [(5, 5), (5, 6)]


def test_nms_thr_is_the_rotated_bev_iou_threshold():
    # 2 x 2 boxes 1 m apart along x: IoU = 2 / 6 = 1/3. Boxes rotated by 90 degrees overlap the same way.
    pair = [[(5, 5, 0.9, 2, 2, 0.0), (6, 5, 0.8, 2, 2, math.pi / 2)], []]
    assert centres(head(dict(nms_type="rotate", nms_thr=0.3)), pair) == [(5, 5)]
    assert centres(head(dict(nms_type="rotate", nms_thr=0.34)), pair) == [(5, 5), (6, 5)]
    # A 4 x 0.4 bar at +45 degrees covers (7, 7) and suppresses a small box there; at -45 degrees it does not.
    for yaw, want in ((math.pi / 4, [(5, 5)]), (-math.pi / 4, [(5, 5), (7, 7)])):
        bar = [[(5, 5, 0.9, 6, 0.4, yaw), (7, 7, 0.8, 0.4, 0.4, 0.0)], []]
        assert centres(head(dict(nms_type="rotate", nms_thr=0.01)), bar) == want


def test_nms_acts_per_task():
    # The same place in two tasks: NMS never suppresses across tasks.
    both = [[(4, 4, 0.9, 1, 1, 0.0)], [(4, 4, 0.8, 1, 1, 0.0)]]
    (res,) = head(dict(min_radius=[100.0, 100.0])).predict_by_feat(maps(both))
    assert res.labels_3d.tolist() == [0, 1]


def test_duplicated_keys_must_agree_with_the_coder():
    head(dict(out_size_factor=1, voxel_size=[1.0, 1.0], pc_range=[0.0, 0.0]))
    with pytest.raises(ValueError, match=r"test_cfg.voxel_size = \[0.5, 0.5\] disagrees with bbox_coder.voxel_size"):
        head(dict(voxel_size=[0.5, 0.5]))
    with pytest.raises(ValueError, match="test_cfg.out_size_factor = 4 disagrees with bbox_coder.out_size_factor = 1"):
        head(dict(out_size_factor=4))
    with pytest.raises(ValueError, match=r"test_cfg.pc_range = \[-51.2, -51.2\] disagrees with bbox_coder.pc_range"):
        head(dict(pc_range=[-51.2, -51.2]))


def test_unimplemented_switches_only_at_their_do_nothing_values():
    head(dict(max_pool_nms=False, max_per_img=20))  # 2 tasks x post_max_size 10: the cap can not bind
    with pytest.raises(ValueError, match="test_cfg.max_pool_nms=True is not supported, only False"):
        head(dict(max_pool_nms=True))
    with pytest.raises(ValueError, match=r"test_cfg.max_per_img=19 would cap .* set it >= 20"):
        head(dict(max_per_img=19))


def test_unknown_keys_are_refused_by_name():
    with pytest.raises(ValueError, match=r"test_cfg has unknown key\(s\) \['nms_threshold'\]"):
        head(dict(nms_threshold=0.2))
    with pytest.raises(ValueError, match=r"train_cfg has unknown key\(s\) \['gaussian_overlaps'\]"):
        head(train_cfg=dict(TRAIN_CFG, gaussian_overlaps=0.1))
    with pytest.raises(TypeError, match="unexpected keyword argument 'share_conv_channels'"):
        head(share_conv_channels=64)
    with pytest.raises(ValueError, match="test_cfg.post_max_size is required"):
        CenterHead(in_channels=4, tasks=TASKS, bbox_coder=CODER, test_cfg=dict(min_radius=[1, 1]))


def test_train_cfg_duplicates_must_agree_with_the_coder():
    with pytest.raises(ValueError, match=r"train_cfg.voxel_size = \[0.5, 0.5, 4.0\] disagrees"):
        head(train_cfg=dict(TRAIN_CFG, voxel_size=[0.5, 0.5, 4.0]))


def _car(x, y):
    return [x + 0.5, y + 0.5, -1.0, 1.0, 1.0, 1.0, 0.0]


def test_dense_reg_multiplies_the_target_slots():
    boxes = [torch.tensor([_car(2, 2), _car(6, 6), _car(10, 10)])]
    from mmengine.structures import InstanceData
    gt = [InstanceData(bboxes_3d=boxes[0], labels_3d=torch.zeros(3, dtype=torch.long))]
    one = head(train_cfg=dict(TRAIN_CFG, max_objs=1)).get_targets(gt, torch.device("cpu"))[0]
    two = head(train_cfg=dict(TRAIN_CFG, max_objs=1, dense_reg=2)).get_targets(gt, torch.device("cpu"))[0]
    assert one.mask.tolist() == [[True]] and two.mask.tolist() == [[True, True]]
    assert int(two.heatmap.eq(1).sum()) == 2


def test_code_weights_weight_the_regression_loss():
    from mmengine.structures import InstanceData
    gt = [InstanceData(bboxes_3d=torch.tensor([_car(4, 4)]), labels_3d=torch.zeros(1, dtype=torch.long))]
    preds = maps([[], []])
    preds[0]["reg"][0, :, 4, 4] = 0.5  # the centre (4.5, 4.5) is half a cell into cell (4, 4)
    preds[0]["height"][0, 0, 4, 4] = 2.0  # only the z entry of the code is off, by 2.5 (target z_gravity -0.5)
    losses = {}
    for w_z in (1.0, 3.0):
        weights = [1.0, 1.0, w_z, 1.0, 1.0, 1.0, 1.0, 1.0]
        out = head(train_cfg=dict(TRAIN_CFG, code_weights=weights)).loss_by_feat(preds, gt)
        losses[w_z] = out["task0.loss_bbox"].item()
    # L1 with loss weight 0.25 over one positive (+1e-4).
    assert losses[3.0] == pytest.approx(3 * losses[1.0], rel=1e-6)
    assert losses[1.0] == pytest.approx(0.25 * 2.5 / (1 + 1e-4), rel=1e-5)
