"""Synthetic labels are exact: the written camera-frame lines convert back to the scene's radar boxes.

References are written here from the definitions (box corners from the local offsets rotated by yaw,
the pinhole projection P2 @ R0_rect @ Tr_velo_to_cam, a separating-axis overlap test), in float64.
"""
import math

import numpy as np
import pytest

from rgd3d_plugin.datasets.synthetic import frame_rng, generate_dataset, generate_frame, get_profile
from rgd3d_plugin.datasets.synthetic.calibration import load_calibration
from rgd3d_plugin.structures.boxes import camera_to_radar_boxes

SEED, FRAMES = 5, 8


def _scenes(fmt, scans):
    profile = get_profile(fmt)
    _, calib = load_calibration(profile)
    return profile, calib, [generate_frame(profile, calib, frame_rng(SEED, i), scans).scene for i in range(FRAMES)]


def _read_labels(path):
    rows = [line.split() for line in path.read_text().splitlines()]
    return [r for r in rows if r[0] != "DontCare"]


def _corners(box):
    """8 corners of one radar box from its definition (bottom centre, extents, yaw), float64 loop."""
    x, y, z, dx, dy, dz, yaw = box
    out = []
    for sz in (0.0, 1.0):
        for sx, sy in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)):
            lx, ly = sx * dx, sy * dy
            out.append((x + math.cos(yaw) * lx - math.sin(yaw) * ly, y + math.sin(yaw) * lx + math.cos(yaw) * ly,
                        z + sz * dz))
    return np.array(out)


def _project(points, calib):
    mat = calib["P2"] @ calib["R0_rect"] @ calib["Tr_velo_to_cam"]
    uvw = np.c_[points, np.ones(len(points))] @ mat.T
    return uvw[:, :2] / uvw[:, 2:3], uvw[:, 2]


def _bev_overlap(a, b):
    """Separating axis test on two BEV rectangles given by their 4 corners (counter-clockwise)."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


@pytest.mark.parametrize("fmt, scans, folder, digits", [("vod", 5, "radar_5_scans", 5), ("tj4d", 1, "", 6)])
def test_labels_round_trip_to_the_scene_boxes(fmt, scans, folder, digits, tmp_path):
    generate_dataset(fmt, tmp_path, FRAMES, seed=SEED, radar_scans=scans)
    profile, calib, scenes = _scenes(fmt, scans)
    height, width = profile.image_shape
    total = 0
    for i, scene in enumerate(scenes):
        rows = _read_labels(tmp_path / folder / "training" / "label_2" / f"{i:0{digits}d}.txt")
        boxes = np.concatenate([scene.boxes, scene.extra_boxes])
        assert [r[0] for r in rows] == list(scene.names) + list(scene.extra_names)
        v = np.array([[float(x) for x in r[1:15]] for r in rows]).reshape(-1, 14)
        hwl, loc, ry = v[:, 7:10], v[:, 10:13], v[:, 13]
        back = camera_to_radar_boxes(loc, hwl[:, [2, 0, 1]], ry, calib)
        np.testing.assert_allclose(back[:, :6], boxes[:, :6], rtol=0, atol=1e-9)
        yaw_err = (back[:, 6] - boxes[:, 6] + math.pi) % (2 * math.pi) - math.pi
        np.testing.assert_allclose(yaw_err, 0.0, atol=1e-9)
        for row, box in zip(v, boxes):  # the 2D box: projected corners, clipped to the image
            uv, depth = _project(_corners(box), calib)
            assert depth.min() > 0
            expected = [max(uv[:, 0].min(), 0), max(uv[:, 1].min(), 0), min(uv[:, 0].max(), width),
                        min(uv[:, 1].max(), height)]
            np.testing.assert_allclose(row[3:7], expected, rtol=0, atol=1e-6)
        total += len(rows)
    assert total > 3 * FRAMES


@pytest.mark.parametrize("fmt", ["vod", "tj4d"])
def test_scene_boxes_stand_on_the_ground_apart_inside_the_image(fmt):
    profile, calib, scenes = _scenes(fmt, 1)
    height, width = profile.image_shape
    for scene in scenes:
        np.testing.assert_allclose(scene.boxes[:, 2], scene.ground_z(scene.boxes[:, 0]), atol=1e-12)
        assert np.all((scene.boxes[:, 6] >= -math.pi) & (scene.boxes[:, 6] < math.pi))
        uv, _ = _project(scene.boxes[:, :3], calib)
        assert np.all((uv[:, 0] > 0) & (uv[:, 0] < width) & (uv[:, 1] > 0) & (uv[:, 1] < height))
        bev = [_corners(b)[:4, :2] for b in scene.boxes]
        for a in range(len(bev)):
            for b in range(a):
                assert not _bev_overlap(bev[a], bev[b])


def test_sizes_and_motion_are_realistic():
    profile, _, scenes = _scenes("vod", 1)
    boxes = np.concatenate([s.boxes for s in scenes])
    names = np.concatenate([s.names for s in scenes])
    speed = np.concatenate([np.linalg.norm(s.velocity, axis=1) for s in scenes])
    moving = np.concatenate([s.moving for s in scenes])
    cars, peds = boxes[names == "Car"], boxes[names == "Pedestrian"]
    assert len(cars) >= FRAMES and len(peds) >= FRAMES
    assert np.all((cars[:, 3] > 3.5) & (cars[:, 3] < 5.1) & (cars[:, 5] > 1.3) & (cars[:, 5] < 1.9))
    assert np.all((peds[:, 3] < 1.0) & (peds[:, 4] < 0.85) & (peds[:, 5] > 1.4) & (peds[:, 5] < 2.0))
    assert np.all(speed[~moving] == 0) and np.all(speed[moving] > 0.5)
    assert 0 < moving[names == "Car"].mean() < 1  # moving and parked cars
    # velocities point along the heading
    vel = np.concatenate([s.velocity for s in scenes])[moving]
    np.testing.assert_allclose(np.arctan2(vel[:, 1], vel[:, 0]), boxes[moving, 6], atol=1e-9)


def test_vod_truncated_column_marks_moving_objects(tmp_path):
    generate_dataset("vod", tmp_path, FRAMES, seed=SEED)
    _, _, scenes = _scenes("vod", 1)
    for i, scene in enumerate(scenes):
        rows = _read_labels(tmp_path / "radar" / "training" / "label_2" / f"{i:05d}.txt")
        assert [int(r[1]) for r in rows] == list(scene.moving.astype(int)) + list(scene.extra_moving.astype(int))
        assert [int(r[2]) for r in rows] == list(scene.occluded) + list(scene.extra_occluded)
