"""Hand-built cases with answers worked out by hand (see each test's comment)."""
import math

import numpy as np
import pytest

from rgd3d_plugin.evaluation import kitti_eval
from tests.evaluation.reference import iou as reference_iou
from tests.evaluation.reference import thresholds_from

CAR = (4.0, 1.5, 1.8)  # l, h, w


def frame(names, locations, dims=None, ry=None, heights=None, scores=None, occluded=None):
    """A KITTI dict; 2D boxes are 100 px wide with the given heights (default 80 px)."""
    n = len(names)
    heights = np.full(n, 80.0) if heights is None else np.asarray(heights, float)
    bbox = np.column_stack([np.full(n, 100.0), np.full(n, 200.0), np.full(n, 200.0), 200.0 + heights])
    return dict(name=np.array(names, dtype=str), truncated=np.zeros(n),
                occluded=np.zeros(n, dtype=np.int64) if occluded is None else np.asarray(occluded),
                alpha=np.zeros(n), bbox=bbox.reshape(n, 4),
                dimensions=np.array([CAR] * n if dims is None else dims, float).reshape(n, 3),
                location=np.array(locations, float).reshape(n, 3),
                rotation_y=np.zeros(n) if ry is None else np.asarray(ry, float),
                score=np.zeros(n) if scores is None else np.asarray(scores, float))


SLOTS = [(x, 1.5, z) for z in (5.0, 12.0, 19.0) for x in (-3.0, 3.0)]  # inside the VoD corridor


def perfect(n, n_frames=7):
    """n cars spread over frames (at most 6 per frame, apart), and perfect detections, distinct scores."""
    gts, dts = [], []
    for f in range(n_frames):
        locs = [SLOTS[(f + k) % 6] for k in range(len(range(f, n, n_frames)))]
        gts.append(frame(["Car"] * len(locs), locs))
        dts.append(frame(["Car"] * len(locs), locs, scores=0.5 + 0.01 * np.arange(len(locs)) + 0.001 * f))
    return gts, dts


def add(frames, extra, at=0):
    """Appends the objects of `extra` to frame `at`."""
    frames = list(frames)
    frames[at] = {k: np.concatenate([frames[at][k], extra[k]]) for k in frames[at]}
    return frames


def r11_of_ones(k):
    """11-point AP when the first k of the 41 interpolated precisions are 1: samples 0, 4, ... below k."""
    return len(range(0, min(k, 41), 4)) / 11 * 100


def test_perfect_detections_with_41_objects():
    gt, dt = perfect(41)
    vod = kitti_eval(gt, dt, protocol="vod")
    assert vod["entire_area"]["Car_3d"] == pytest.approx(100.0)
    assert vod["entire_area"]["Car_bev"] == pytest.approx(100.0)
    assert vod["roi"]["Car_3d"] == pytest.approx(100.0)
    assert vod["entire_area"]["Pedestrian_3d"] == 0.0  # no pedestrians at all
    assert vod["entire_area"]["mAP_3d"] == pytest.approx(100.0 / 3)
    assert kitti_eval(gt, dt, protocol="kitti")["Car_3d_easy"] == pytest.approx(100.0)
    # TJ4D sums all 41 samples and divides by 40: a perfect detector scores 41/40
    tj4d = kitti_eval(gt, dt, protocol="tj4d")
    assert tj4d["Car_3d_easy_strict"] == pytest.approx(102.5)
    assert tj4d["Car_bev_hard_loose"] == pytest.approx(102.5)


def test_perfect_detections_with_10_objects_give_the_lower_values():
    # 10 TPs over 10 objects: only the first 10 of the 41 samples are 1
    gt, dt = perfect(10)
    assert kitti_eval(gt, dt, protocol="vod")["entire_area"]["Car_3d"] == pytest.approx(3 / 11 * 100)
    assert kitti_eval(gt, dt, protocol="kitti")["Car_3d_moderate"] == pytest.approx(9 / 40 * 100)
    assert kitti_eval(gt, dt, protocol="tj4d")["Car_3d_moderate_strict"] == pytest.approx(10 / 40 * 100)


def test_no_detections_score_zero():
    gt, _ = perfect(41)
    empty = [frame([], []) for _ in gt]
    vod = kitti_eval(gt, empty, protocol="vod")
    assert all(v == 0.0 for row in vod.values() for v in row.values())
    assert all(v == 0.0 for v in kitti_eval(gt, empty, protocol="tj4d").values())


def test_one_false_positive_above_every_true_positive():
    # the FP is in every threshold's count: precision (k+1)/(k+2), interpolated to 41/42 everywhere
    gt, dt = perfect(41)
    dt = add(dt, frame(["Car"], [(0.0, 1.5, 45.0)], scores=[1.0]))
    assert kitti_eval(gt, dt, protocol="vod")["entire_area"]["Car_3d"] == pytest.approx(100 * 41 / 42)
    assert kitti_eval(gt, dt, protocol="kitti")["Car_3d_easy"] == pytest.approx(100 * 41 / 42)
    assert kitti_eval(gt, dt, protocol="tj4d")["Car_3d_easy_strict"] == pytest.approx(41 * 41 / 42 / 40 * 100)


def test_dont_care_lines_are_not_ground_truth_and_do_not_hide_3d_false_positives():
    gt, dt = perfect(41)
    gt = add(gt, frame(["DontCare"], [(-1000.0, -1000.0, -1000.0)], dims=[(-1.0, -1.0, -1.0)], ry=[-10.0]))
    assert kitti_eval(gt, dt, protocol="vod")["entire_area"]["Car_3d"] == pytest.approx(100.0)
    # a detection on the DontCare 2D region: only the 2D metric honours DontCare, so it is a FP here
    on_dc = frame(["Car"], [(0.0, 1.5, 45.0)], scores=[1.0])
    on_dc["bbox"] = gt[0]["bbox"][-1:].copy()
    dt = add(dt, on_dc)
    assert kitti_eval(gt, dt, protocol="vod")["entire_area"]["Car_3d"] == pytest.approx(100 * 41 / 42)


def test_ignored_ground_truth_is_neither_missed_nor_a_false_positive():
    gt, dt = perfect(41)
    small = frame(["Car"] * 5, [(-20.0 + 6.0 * i, 1.5, 40.0) for i in range(5)], heights=[30.0] * 5)
    gt_more = add(gt, small)
    vod = kitti_eval(gt_more, dt, protocol="vod")["entire_area"]
    assert vod["Car_3d"] == pytest.approx(100.0)  # 30 px <= 40 px: ignored, not missed
    hit = frame(["Car"] * 5, small["location"], heights=[50.0] * 5, scores=[0.9] * 5)
    dt_more = add(dt, hit)
    assert kitti_eval(gt_more, dt_more, protocol="vod")["entire_area"]["Car_3d"] == pytest.approx(100.0)
    # KITTI: occlusion 1 is ignored at easy but counts at moderate
    occl = frame(["Car"] * 5, small["location"], heights=[50.0] * 5, occluded=[1] * 5)
    gt_occl = add(gt, occl)
    kitti = kitti_eval(gt_occl, dt, protocol="kitti")
    assert kitti["Car_3d_easy"] == pytest.approx(100.0)
    assert kitti["Car_3d_moderate"] < 100.0


def test_small_detection_of_another_class_is_ignored_before_the_class_check():
    # A 20 px Pedestrian detection with the top score lies on car 0. The devkit tests the height
    # before the class, so it is an ignored detection of class Car: pass 1 gives car 0 to it (no TP),
    # leaving 40 thresholds over 41 objects -> samples 0..39 are 1 -> R11 = 10/11.
    gt, dt = perfect(41)
    dt = add(dt, frame(["Pedestrian"], [gt[0]["location"][0]], dims=[CAR], heights=[20.0], scores=[0.99]))
    vod = kitti_eval(gt, dt, protocol="vod")["entire_area"]
    assert vod["Car_3d"] == pytest.approx(100 * 10 / 11)
    # TJ4D checks only the class: the pedestrian takes no part in the Car evaluation
    assert kitti_eval(gt, dt, protocol="tj4d")["Car_3d_easy_strict"] == pytest.approx(102.5)


def test_vod_corridor_ignores_objects_outside_it():
    gt, dt = perfect(41)
    gt = add(gt, frame(["Car"] * 10, [(10.0, 1.5, 10.0 + 2.5 * i) for i in range(10)]))  # x = 10: outside
    vod = kitti_eval(gt, dt, protocol="vod")
    assert vod["roi"]["Car_3d"] == pytest.approx(100.0)
    k = len(thresholds_from([s for d in dt for s in d["score"]], 51))
    assert vod["entire_area"]["Car_3d"] == pytest.approx(r11_of_ones(k))
    assert vod["entire_area"]["Car_3d"] < 100.0


def test_tj4d_levels_are_cumulative_ranges():
    # per frame one car at rho ~ 30 m (level 0), one at ~ 60 m (level 1), one at ~ 80 m (level 2)
    near, mid, far = (0.0, 1.5, 30.0), (0.0, 1.5, 60.0), (0.0, 1.5, 80.0)
    gt = [frame(["Car"] * 3, [near, mid, far]) for _ in range(41)]
    scores = 0.5 + 0.001 * np.arange(41)
    dt = [frame(["Car"], [near], scores=[s]) for s in scores]
    tj4d = kitti_eval(gt, dt, protocol="tj4d")
    assert tj4d["Car_3d_easy_strict"] == pytest.approx(102.5)
    for level, num_gt in (("moderate", 82), ("hard", 123)):
        k = len(thresholds_from(list(scores), num_gt))
        assert tj4d[f"Car_3d_{level}_strict"] == pytest.approx(k / 40 * 100)
    # far detections of the far objects are TPs only once the level includes them, never FPs
    dt_far = [frame(["Car"] * 2, [near, far], scores=[s, s - 0.2]) for s in scores]
    assert kitti_eval(gt, dt_far, protocol="tj4d")["Car_3d_easy_strict"] == pytest.approx(102.5)


def test_vod_1_0_3_switch_adds_0_01_rad_to_detections():
    # each detection is its object shifted 1.326 m along the heading and turned by -0.01 rad:
    # IoU 0.502 once 1.0.3 adds its 0.01 rad, 0.4985 without (below Car's 0.5)
    dx = 4 * (1 - 0.502) / (1 + 0.502)
    ry = 0.3
    gt = [frame(["Car"], [(0.0, 1.5, 10.0)], ry=[ry]) for _ in range(41)]
    dt = [frame(["Car"], [(dx * math.cos(ry), 1.5, 10.0 - dx * math.sin(ry))], ry=[ry - 0.01], scores=[0.5 + 0.01 * i])
          for i in range(41)]
    assert reference_iou(gt[0], 0, dt[0], 0, "bev") < 0.5 < reference_iou(gt[0], 0, dt[0], 0, "bev", 0.01)
    assert kitti_eval(gt, dt, protocol="vod")["entire_area"]["Car_bev"] == 0.0
    on = kitti_eval(gt, dt, protocol="vod", vod_devkit_1_0_3=True)["entire_area"]
    assert on["Car_bev"] == pytest.approx(100.0)
    assert on["Car_3d"] == pytest.approx(100.0)


def test_zero_over_zero_precision_is_nan_as_in_the_devkits():
    # GT 0 (30 px: ignored) and GT 1 overlap; the counting detection (score 0.5) lies on both, an
    # ignored 20 px detection (0.9) too. Pass 1: GT 0 takes the 0.9 one, GT 1 the 0.5 one (a TP, the
    # only threshold). Pass 2 at 0.5: GT 0 prefers the counting detection, GT 1 takes the ignored
    # one: tp = fp = 0 and the devkit's precision is 0 / 0.
    gt = [frame(["Car", "Car"], [(0.0, 1.5, 10.0), (0.3, 1.5, 10.0)], heights=[30.0, 80.0])]
    dt = [frame(["Car", "Car"], [(0.15, 1.5, 10.0)] * 2, heights=[80.0, 20.0], scores=[0.5, 0.9])]
    assert math.isnan(kitti_eval(gt, dt, protocol="vod")["entire_area"]["Car_3d"])
