"""Box geometry against float64 loops from the definitions, hand-computed cases and the real labels."""
import glob
import math
import os

import numpy as np
import pytest
import torch

from rgd3d_plugin.datasets.kitti_io import read_calib, read_label
from rgd3d_plugin.structures import (
    box_corners_3d,
    camera_to_radar_boxes,
    points_in_boxes,
    radar_boxes_to_kitti_annos,
    radar_to_camera_boxes,
    wrap_angle,
)

# A radar -> camera transform without the small calibration rotation: camera x = -radar y,
# camera y = -radar z, camera z = radar x, plus a translation.
TR = np.array([[0.0, -1.0, 0.0, 0.1], [0.0, 0.0, -1.0, 0.2], [1.0, 0.0, 0.0, 0.3], [0.0, 0.0, 0.0, 1.0]])
P2 = np.array([[1000.0, 0.0, 500.0, 0.0], [0.0, 1000.0, 300.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0, 0, 0, 1.0]])
CALIB = dict(P2=P2, R0_rect=np.eye(4), Tr_velo_to_cam=TR)


def _random_boxes(rng, k):
    return np.concatenate([rng.uniform(-20, 20, (k, 3)), rng.uniform(0.3, 5, (k, 3)),
                           rng.uniform(-math.pi, math.pi, (k, 1))], axis=1)


def test_wrap_angle_interval_and_congruence():
    angles = np.array([-10.0, -math.pi, -3.0, 0.0, 3.0, math.pi, 7.5, 100.0])
    wrapped = wrap_angle(angles)
    assert np.all(wrapped >= -math.pi) and np.all(wrapped < math.pi)
    k = (angles - wrapped) / (2 * math.pi)
    np.testing.assert_allclose(k, np.round(k), atol=1e-12)
    assert wrap_angle(np.array([math.pi]))[0] == pytest.approx(-math.pi)  # pi belongs to the next period
    torch.testing.assert_close(wrap_angle(torch.from_numpy(angles)), torch.from_numpy(wrapped))


def test_box_corners_hand_case():
    # A 4 x 2 x 1.5 box at (10, 5, -1) heading along +y (yaw = pi/2): its local +x points to +y.
    box = np.array([[10.0, 5.0, -1.0, 4.0, 2.0, 1.5, math.pi / 2]])
    corners = box_corners_3d(box)[0]
    expected_bottom = [(11, 3), (11, 7), (9, 7), (9, 3)]  # local (-2,-1), (2,-1), (2,1), (-2,1) rotated by 90 deg
    np.testing.assert_allclose(corners[:4, :2], expected_bottom, atol=1e-12)
    np.testing.assert_allclose(corners[4:, :2], expected_bottom, atol=1e-12)
    np.testing.assert_allclose(corners[:, 2], [-1] * 4 + [0.5] * 4)


def test_box_corners_match_loop_oracle_and_are_ccw():
    rng = np.random.default_rng(0)
    boxes = _random_boxes(rng, 20)
    corners = box_corners_3d(boxes)
    for k, (x, y, z, dx, dy, dz, yaw) in enumerate(boxes):
        for j, (sx, sy, sz) in enumerate([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0),
                                          (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]):
            lx, ly = sx * dx / 2, sy * dy / 2
            expected = (x + math.cos(yaw) * lx - math.sin(yaw) * ly, y + math.sin(yaw) * lx + math.cos(yaw) * ly,
                        z + sz * dz)
            np.testing.assert_allclose(corners[k, j], expected, atol=1e-12)
    bev = corners[:, :4, :2]
    area2 = np.sum(bev[:, :, 0] * np.roll(bev[:, :, 1], -1, 1) - np.roll(bev[:, :, 0], -1, 1) * bev[:, :, 1], 1)
    np.testing.assert_allclose(area2 / 2, boxes[:, 3] * boxes[:, 4], rtol=1e-12)  # positive: counter-clockwise
    torch.testing.assert_close(box_corners_3d(torch.from_numpy(boxes)), torch.from_numpy(corners))


def test_points_in_boxes_matches_brute_force():
    rng = np.random.default_rng(1)
    boxes = _random_boxes(rng, 6)
    points = np.concatenate([rng.uniform(-25, 25, (3000, 3)),
                             boxes[:, :3] + rng.uniform(-1, 1, (6, 3))], axis=0)  # some near each centre
    mask = points_in_boxes(points, boxes)
    expected = np.zeros_like(mask)
    for k, (x, y, z, dx, dy, dz, yaw) in enumerate(boxes):
        for n, (px, py, pz) in enumerate(points):
            # the point in the box frame: rotate the offset by -yaw
            lx = math.cos(-yaw) * (px - x) - math.sin(-yaw) * (py - y)
            ly = math.sin(-yaw) * (px - x) + math.cos(-yaw) * (py - y)
            expected[n, k] = abs(lx) <= dx / 2 and abs(ly) <= dy / 2 and 0 <= pz - z <= dz
    assert expected.sum() > 6
    np.testing.assert_array_equal(mask, expected)
    np.testing.assert_array_equal(points_in_boxes(torch.from_numpy(points), torch.from_numpy(boxes)).numpy(),
                                  expected)


def test_camera_to_radar_hand_case():
    # camera bottom centre (1, 2, 10) -> radar: x = z_cam - 0.3, y = -(x_cam - 0.1), z = -(y_cam - 0.2)
    boxes = camera_to_radar_boxes(np.array([[1.0, 2.0, 10.0]]), np.array([[4.0, 1.5, 2.0]]), np.array([0.0]), CALIB)
    np.testing.assert_allclose(boxes, [[9.7, -0.9, -1.8, 4.0, 2.0, 1.5, -math.pi / 2]], atol=1e-12)
    # ry = -pi/2 (heading along camera +z, i.e. radar +x) gives yaw 0
    boxes = camera_to_radar_boxes(np.zeros((1, 3)), np.ones((1, 3)), np.array([-math.pi / 2]), CALIB)
    assert boxes[0, 6] == pytest.approx(0.0)


def _sample_frames(root):
    for label_path in sorted(glob.glob(os.path.join(root, "label_2", "*.txt"))):
        frame = os.path.basename(label_path)[:-4]
        yield read_label(label_path), read_calib(os.path.join(root, "calib", frame + ".txt"))


@pytest.mark.parametrize("which", ["vod", "tj4d"])
def test_camera_radar_camera_round_trip_on_sample_labels(which, request):
    # Only the fixture of `which`: a missing folder of the other dataset must not skip this one.
    root = (request.getfixturevalue("vod_example") / "radar" / "training" if which == "vod"
            else request.getfixturevalue("tj4d_sample") / "training")
    frames = list(_sample_frames(str(root)))
    assert len(frames) == (3 if which == "vod" else 41)
    for annos, calib in frames:
        boxes = camera_to_radar_boxes(annos["location"], annos["dimensions"], annos["rotation_y"], calib)
        loc, dims, ry = radar_to_camera_boxes(boxes, calib)
        np.testing.assert_allclose(loc, annos["location"], atol=1e-9)
        np.testing.assert_array_equal(dims, annos["dimensions"])
        # identity up to the angle's period: some VoD labels have ry < -pi
        np.testing.assert_allclose(wrap_angle(ry - annos["rotation_y"]), 0.0, atol=1e-12)


def test_radar_camera_radar_round_trip():
    rng = np.random.default_rng(2)
    boxes = _random_boxes(rng, 50)
    back = camera_to_radar_boxes(*radar_to_camera_boxes(boxes, CALIB), CALIB)
    np.testing.assert_allclose(back, boxes, atol=1e-9)


def test_kitti_annos_projection_filtering_and_clipping():
    image_shape = (600, 1000)
    limit = [0, -20, -3, 50, 20, 2]
    boxes = np.array([
        [10.0, 0.0, -1.0, 4.0, 2.0, 1.5, 0.3],   # in front, inside the image
        [10.0, 4.5, -1.0, 4.0, 2.0, 1.5, 0.0],   # crosses the left image border: clipped
        [10.0, 19.0, -1.0, 4.0, 2.0, 1.5, 0.0],  # in range but left of the image: dropped
        [55.0, 0.0, -1.0, 4.0, 2.0, 1.5, 0.0],   # in the image but beyond xmax: dropped
        [10.0, 0.0, -1.0, 4.0, 2.0, 1.5, 7.0],   # yaw outside [-pi, pi): wrapped
    ])
    annos = radar_boxes_to_kitti_annos(boxes, np.array([0.9, 0.8, 0.7, 0.6, 0.5]), np.array([0, 1, 2, 0, 2]),
                                       ["Car", "Pedestrian", "Cyclist"], CALIB, image_shape, limit)
    np.testing.assert_array_equal(annos["name"], ["Car", "Pedestrian", "Cyclist"])
    np.testing.assert_allclose(annos["score"], [0.9, 0.8, 0.5])
    kept = boxes[[0, 1, 4]]
    for i, box in enumerate(kept):
        # 2D box oracle: project the corners one by one with P2 @ Tr (R0 = identity)
        uv = []
        for corner in box_corners_3d(box[None])[0]:
            cam = P2 @ TR @ np.append(corner, 1.0)
            uv.append((cam[0] / cam[2], cam[1] / cam[2]))
        uv = np.array(uv)
        expected = [max(uv[:, 0].min(), 0), max(uv[:, 1].min(), 0), min(uv[:, 0].max(), 1000),
                    min(uv[:, 1].max(), 600)]
        np.testing.assert_allclose(annos["bbox"][i], expected, rtol=1e-12)
        x, z = annos["location"][i, 0], annos["location"][i, 2]
        ry = annos["rotation_y"][i]
        assert -math.pi <= ry < math.pi
        assert ry == pytest.approx(float(wrap_angle(-box[6] - math.pi / 2)))
        # alpha is the observation angle ry - atan2(x, z), wrapped
        assert annos["alpha"][i] == pytest.approx(float(wrap_angle(ry - math.atan2(x, z))))
    assert annos["bbox"][1, 0] == 0.0  # clipped at the left border
    np.testing.assert_allclose(annos["dimensions"], kept[:, [3, 5, 4]])


def test_kitti_annos_empty_and_bad_input():
    annos = radar_boxes_to_kitti_annos(np.zeros((0, 7)), np.zeros(0), np.zeros(0, np.int64), ["Car"], CALIB,
                                       (600, 1000), [0, -20, -3, 50, 20, 2])
    assert annos["bbox"].shape == (0, 4) and annos["location"].shape == (0, 3) and annos["name"].shape == (0,)
    with pytest.raises(ValueError, match=r"boxes must have shape \[M, 7\]"):
        radar_boxes_to_kitti_annos(np.zeros((2, 6)), np.zeros(2), np.zeros(2), ["Car"], CALIB, (1, 1), [0] * 6)
    with pytest.raises(ValueError, match=r"labels must lie in \[0, 1\)"):
        radar_boxes_to_kitti_annos(np.zeros((1, 7)), np.zeros(1), np.array([3]), ["Car"], CALIB, (1, 1), [0] * 6)
    with pytest.raises(ValueError, match="different lengths"):
        camera_to_radar_boxes(np.zeros((2, 3)), np.zeros((1, 3)), np.zeros(2), CALIB)
    with pytest.raises(KeyError, match="no 'Tr_velo_to_cam'"):
        camera_to_radar_boxes(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), dict(R0_rect=np.eye(4)))
    with pytest.raises(ValueError, match=r"boxes must have shape \[K, 7\]"):
        box_corners_3d(np.zeros((3, 5)))
