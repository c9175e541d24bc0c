"""Where the official scripts' rotated IoU departs from the exact result, and our exact overlaps there.

TJ4DRadSet's official script and the VoD devkit use the KITTI rotated-IoU kernel in float32: it is off
for small, nearly parallel boxes far away, and gives 0 or 1/3 for exactly coincident boxes. Ours is
exact: the examples below are checked against closed forms, and, where the VoD devkit is installed,
the devkit's own kernel is run on the same pairs.
"""
import math

import numpy as np
import pytest

from rgd3d_plugin.evaluation import kitti_eval
from rgd3d_plugin.structures.rotated_overlap import bev_iou, camera_iou_3d
from rgd3d_plugin.testing.vod_devkit import devkit_bev_iou


def rotated_square_iou(side: float, angle: float) -> float:
    """IoU of a square and the same square turned by `angle` (0 < angle < pi / 2) about its centre.

    With h = side / 2, the turned square's edge x cos(a) + y sin(a) = h cuts the corner (h, h) off
    the first square along the legs h - h tan(a / 2) (on x = h) and h - h (1 - sin a) / cos a (on
    y = h); four such triangles are outside.
    """
    h = side / 2
    legs = (h - h * math.tan(angle / 2)) * (h - h * (1 - math.sin(angle)) / math.cos(angle))
    inter = side * side - 2 * legs
    return inter / (2 * side * side - inter)


@pytest.mark.parametrize("x, z", [(0.0, 0.0), (50.0, 50.0), (-40.0, 60.0)])
@pytest.mark.parametrize("angle", [1e-3, 1e-2, 0.3])
def test_small_nearly_parallel_boxes_far_away_are_exact(x, z, angle):
    # a 0.6 m square (a pedestrian) and itself turned by `angle`, up to 72 m away, on a heading of 0.7 rad
    a = np.array([[x, z, 0.6, 0.6, 0.7]])
    b = np.array([[x, z, 0.6, 0.6, 0.7 + angle]])
    expect = rotated_square_iou(0.6, angle)
    assert bev_iou(a, b)[0, 0] == pytest.approx(expect, rel=1e-12, abs=1e-12)
    assert bev_iou(b, a)[0, 0] == pytest.approx(expect, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("x, z", [(0.0, 0.0), (50.0, 50.0)])
def test_parallel_shift_far_away_is_exact(x, z):
    # shifted d along the common heading (cos ry, -sin ry): IoU (l - d) / (l + d); 0.41 / 0.79 here
    ry, d = 0.7, 0.19
    a = np.array([[x, z, 0.6, 0.6, ry]])
    b = a + [d * math.cos(ry), -d * math.sin(ry), 0, 0, 0]
    assert bev_iou(a, b)[0, 0] == pytest.approx(0.41 / 0.79, rel=1e-12)


@pytest.mark.parametrize("box", [
    [3.0, 1.5, 20.0, 4.0, 1.5, 1.8, 0.0],          # axis-aligned
    [-7.3, 1.2, 35.1, 4.2, 1.6, 1.9, math.pi / 2],  # a quarter turn
    [40.0, 1.7, 55.0, 0.6, 1.7, 0.6, 1.234],        # a small box far away
    [0.2, 1.4, 8.0, 12.0, 3.5, 2.6, -2.9],          # a long one (the float32 kernel: 1/3)
    [1.0, 1.5, 2.0, 4.0, 1.5, 2.0, 0.3],            # (the float32 kernel: 0)
])
def test_coincident_boxes_have_iou_one(box):
    b3 = np.array([box])
    bev = b3[:, [0, 2, 3, 5, 6]]
    assert bev_iou(bev, bev)[0, 0] == pytest.approx(1.0, abs=1e-12)
    assert camera_iou_3d(b3, b3)[0, 0] == pytest.approx(1.0, abs=1e-12)


def test_an_exact_copy_of_the_ground_truth_scores_perfectly():
    # 30 objects of each class, one per frame, apart; the detections are exact copies (distinct scores).
    # With n <= 41 counting objects each true positive is its own sample: AP = n / 40 = 75 %, strict
    # and loose alike; a kernel that gives coincident boxes IoU 0 or 1/3 scores less.
    dims = {"Car": (4.0, 1.5, 1.8), "Pedestrian": (0.6, 1.7, 0.6), "Cyclist": (1.8, 1.6, 0.7),
            "Truck": (8.0, 3.0, 2.5)}
    rng = np.random.default_rng(7)
    gt, dt = [], []
    for f in range(30):
        names = np.array(list(dims))
        loc = np.array([[-18.0 + 12 * i, 1.5, rng.uniform(5, 45)] for i in range(4)])
        frame = dict(name=names, truncated=np.zeros(4), occluded=np.zeros(4, np.int64), alpha=np.zeros(4),
                     bbox=np.tile([100.0, 200.0, 200.0, 300.0], (4, 1)), dimensions=np.array(list(dims.values())),
                     location=loc, rotation_y=rng.uniform(-math.pi, math.pi, 4))
        gt.append(dict(frame, score=np.zeros(4)))
        dt.append(dict(frame, score=np.full(4, 0.5 + 0.01 * f)))
    result = kitti_eval(gt, dt, protocol="tj4d")
    for cls in dims:
        for metric in ("3d", "bev"):
            for tag in ("strict", "loose"):
                assert result[f"{cls}_{metric}_easy_{tag}"] == pytest.approx(75.0, abs=1e-9)
    assert result["mAP_3d_easy"] == pytest.approx(75.0, abs=1e-9)


@pytest.mark.slow
def test_the_devkits_float32_kernel_departs_on_the_same_pairs(vod_devkit_python):
    # two coincident pairs: the kernel gives 1/3 and 0 (its known bug), ours 1
    coincident = np.array([[0.2, 8.0, 12.0, 2.6, -2.9], [1.0, 2.0, 4.0, 2.0, 0.3]])
    theirs = devkit_bev_iou(vod_devkit_python, coincident, coincident).diagonal()
    np.testing.assert_allclose(theirs, [1 / 3, 0.0], atol=1e-6)
    np.testing.assert_allclose(bev_iou(coincident, coincident).diagonal(), [1.0, 1.0], atol=1e-12)
    # a 0.6 m square 71 m away and itself turned by 1e-3 rad: the kernel returns an IoU above 1
    a = np.array([[50.0, 50.0, 0.6, 0.6, 1.3]])
    b = a + [0, 0, 0, 0, 1e-3]
    exact = rotated_square_iou(0.6, 1e-3)
    theirs = devkit_bev_iou(vod_devkit_python, a, b)[0, 0]
    assert theirs > 1.0 and abs(theirs - exact) > 0.1
    assert bev_iou(a, b)[0, 0] == pytest.approx(exact, rel=1e-12)
