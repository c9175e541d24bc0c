"""Rotated overlaps against an independent polygon intersection and a Monte Carlo estimate."""
import math

import numpy as np
import pytest

from rgd3d_plugin.structures.rotated_overlap import (
    bev_corners,
    bev_intersection_aligned,
    bev_iou,
    camera_iou_3d,
    camera_ious_aligned,
)
from tests.evaluation.reference import intersection_area as reference_intersection


def monte_carlo_intersection(box_a, box_b, n=400_000, seed=0):
    """Uniform samples in a's rectangle, tested against b in b's local frame."""
    rng = np.random.default_rng(seed)
    x, z, length, w, ry = box_a
    u, v = rng.uniform(-length / 2, length / 2, n), rng.uniform(-w / 2, w / 2, n)
    px = x + u * math.cos(ry) + v * math.sin(ry)
    pz = z - u * math.sin(ry) + v * math.cos(ry)
    bx, bz, bl, bw, bry = box_b
    du, dv = px - bx, pz - bz
    lu = du * math.cos(bry) - dv * math.sin(bry)
    lv = du * math.sin(bry) + dv * math.cos(bry)
    inside = (np.abs(lu) <= bl / 2) & (np.abs(lv) <= bw / 2)
    return length * w * inside.mean(), length * w * math.sqrt(inside.mean() * (1 - inside.mean()) / n)


def _random_boxes(rng, n):
    return np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(0.3, 5, n),
                            rng.uniform(0.3, 3, n), rng.uniform(-4, 4, n)])


def test_corners_are_counter_clockwise_with_the_kitti_heading():
    c = bev_corners(np.array([[1.0, 2.0, 4.0, 2.0, math.pi / 2]]))[0]
    # ry = pi/2: the heading is (0, -1), so the length runs along -z
    np.testing.assert_allclose(c, [[2, 0], [2, 4], [0, 4], [0, 0]], atol=1e-12)
    signed = 0.5 * sum(c[i, 0] * c[(i + 1) % 4, 1] - c[(i + 1) % 4, 0] * c[i, 1] for i in range(4))
    assert signed == pytest.approx(8.0)


def test_random_pairs_match_vertex_enumeration():
    rng = np.random.default_rng(1)
    a, b = _random_boxes(rng, 300), _random_boxes(rng, 300)
    ours = bev_intersection_aligned(a, b)
    ref = np.array([reference_intersection(p, q) for p, q in zip(a, b)])
    assert (ref > 0).sum() > 100  # the set exercises real overlaps
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("seed", [2, 3])
def test_random_pairs_match_monte_carlo(seed):
    rng = np.random.default_rng(seed)
    a, b = _random_boxes(rng, 4), _random_boxes(rng, 4)
    b[:, :2] = a[:, :2] + rng.uniform(-1, 1, (4, 2))  # make them overlap
    ours = bev_intersection_aligned(a, b)
    for i in range(4):
        est, sd = monte_carlo_intersection(a[i], b[i], seed=seed)
        assert abs(ours[i] - est) <= 5 * sd + 1e-9


@pytest.mark.parametrize("a, b, area", [
    ([0, 0, 4, 2, 0.3], [0, 0, 4, 2, 0.3], 8.0),                       # identical
    ([0, 0, 4, 2, 0.7], [0, 0, 2, 1, 0.7], 2.0),                       # nested, same heading
    ([0, 0, 6, 6, 0.0], [0.5, -0.5, 2, 1, 1.1], 2.0),                  # nested, rotated
    ([0, 0, 2, 2, 0.0], [2, 0, 2, 2, 0.0], 0.0),                       # touching along an edge
    ([0, 0, 2, 2, 0.0], [2, 2, 2, 2, 0.0], 0.0),                       # touching at a corner
    ([0, 0, 2, 2, 0.0], [1 + math.sqrt(2), 0, 2, 2, math.pi / 4], 0.0),  # touching corner to edge
    ([0, 0, 2, 2, 0.0], [0, 0, 2, 2, math.pi / 4], 8 * (math.sqrt(2) - 1)),  # the regular octagon
    ([0, 0, 4, 1, 0.0], [0, 0, 4, 1, math.pi / 2], 1.0),               # a cross
    ([0, 0, 2, 2, 0.0], [1, 1, 2, 2, 0.0], 1.0),                       # quarter overlap
    ([0, 0, 0, 2, 0.0], [0, 0, 2, 2, 0.0], 0.0),                       # a zero-length box
])
def test_special_configurations(a, b, area):
    ours = bev_intersection_aligned(np.array([a], float), np.array([b], float))[0]
    assert ours == pytest.approx(area, abs=1e-9)
    assert reference_intersection(a, b) == pytest.approx(area, abs=1e-9)
    swapped = bev_intersection_aligned(np.array([b], float), np.array([a], float))[0]
    assert swapped == pytest.approx(area, abs=1e-9)


def test_far_from_origin_stays_exact():
    # b is a shifted 1 m along the common heading (cos ry, -sin ry): overlap 3 x 2
    a = np.array([[1e4, -2e4, 4.0, 2.0, 0.2]])
    b = a + [math.cos(0.2), -math.sin(0.2), 0, 0, 0]
    assert bev_intersection_aligned(a, b)[0] == pytest.approx(6.0, rel=1e-9)


def test_bev_iou_all_pairs_and_3d_vertical_overlap():
    rng = np.random.default_rng(4)
    a, b = _random_boxes(rng, 5), _random_boxes(rng, 6)
    iou = bev_iou(a, b)
    for i in range(5):
        for j in range(6):
            inter = reference_intersection(a[i], b[j])
            expect = inter / (a[i, 2] * a[i, 3] + b[j, 2] * b[j, 3] - inter)
            assert iou[i, j] == pytest.approx(expect, abs=1e-9)
    # 3D: camera y points down, a box spans [y - h, y]
    a3 = np.array([[0, 2.0, 0, 4, 2.0, 2, 0.0]])     # y in [0, 2]
    b3 = np.array([[1, 1.5, 0, 4, 1.0, 2, 0.0],      # y in [0.5, 1.5]: inside vertically
                   [1, 5.0, 0, 4, 2.0, 2, 0.0],      # y in [3, 5]: no vertical overlap
                   [0, 3.0, 0, 4, 2.0, 2, 0.0]])     # y in [1, 3]: half
    iou3 = camera_iou_3d(a3, b3)[0]
    np.testing.assert_allclose(iou3, [6 * 1 / (16 + 8 - 6), 0.0, 8 / (16 + 16 - 8)], atol=1e-12)
    bev, iou_3d = camera_ious_aligned(np.repeat(a3, 3, 0), b3)
    np.testing.assert_allclose(bev, [6 / 10, 6 / 10, 1.0], atol=1e-12)
    np.testing.assert_allclose(iou_3d, iou3, atol=1e-12)


def test_bad_boxes_are_rejected():
    with pytest.raises(ValueError, match=r"boxes_a must have shape \[N, 5\]"):
        bev_iou(np.zeros((2, 4)), np.zeros((2, 5)))
    with pytest.raises(ValueError, match="boxes_b contains NaN"):
        bev_iou(np.zeros((1, 5)), np.full((1, 5), np.nan))
    with pytest.raises(ValueError, match="negative sizes"):
        camera_iou_3d(np.array([[0, 0, 0, -1, 1, 1, 0.0]]), np.zeros((1, 7)))
    with pytest.raises(ValueError, match="same length"):
        bev_intersection_aligned(np.zeros((2, 5)), np.zeros((3, 5)))
