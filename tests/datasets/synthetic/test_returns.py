"""Synthetic radar returns: on the objects' boxes, falling with range, with consistent Doppler and RCS."""
import math

import numpy as np
import pytest

from rgd3d_plugin.datasets.synthetic import frame_rng, generate_frame, get_profile
from rgd3d_plugin.datasets.synthetic.calibration import load_calibration
from rgd3d_plugin.datasets.synthetic.returns import expected_object_returns


def _frames(fmt, n, scans=1, noise=1.0, seed=2):
    profile = get_profile(fmt)
    _, calib = load_calibration(profile)
    return profile, [generate_frame(profile, calib, frame_rng(seed, i), scans, noise=noise) for i in range(n)]


def _local(points, box):
    """Offsets of points from a radar box's bottom centre in the box's axes (float64, from the definition)."""
    d = points[:, :3].astype(np.float64) - box[:3]
    c, s = math.cos(box[6]), math.sin(box[6])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], 1)


def _object_points(profile, frame):
    """(object index, scan, local offsets in the box moved back to the scan's time, range) per object point."""
    for j, box in enumerate(frame.scene.boxes):
        for k in np.unique(frame.point_scan[frame.point_object == j]):
            mask = (frame.point_object == j) & (frame.point_scan == k)
            moved = box.copy()
            moved[:3] -= k * profile.sensor.scan_period * frame.scene.velocity[j]
            sensor = np.array([-frame.scene.ego_speed * k * profile.sensor.scan_period, 0.0, 0.0])
            rng = np.linalg.norm(frame.points[mask, :3] - sensor, axis=1)
            yield j, k, _local(frame.points[mask], moved), rng, box


@pytest.mark.parametrize("fmt, scans", [("vod", 5), ("tj4d", 1)])
def test_points_without_noise_lie_on_their_box(fmt, scans):
    profile, frames = _frames(fmt, 6, scans, noise=0.0)
    checked = 0
    for frame in frames:
        for _, _, local, _, box in _object_points(profile, frame):
            tol = 1e-4  # float32 rows
            assert np.all(np.abs(local[:, 0]) <= box[3] / 2 + tol) and np.all(np.abs(local[:, 1]) <= box[4] / 2 + tol)
            assert np.all((local[:, 2] >= -tol) & (local[:, 2] <= box[5] + tol))
            # on the sensor-facing side: within 30 % of the extent behind a surface
            depth = np.minimum(box[3] / 2 - np.abs(local[:, 0]), box[4] / 2 - np.abs(local[:, 1]))
            assert np.all(depth <= 0.3 * max(box[3], box[4]) + tol)
            checked += len(local)
        clutter = frame.points[frame.point_object == -1]
        for box in frame.scene.boxes:  # clutter keeps 0.3 m away from every box
            local = _local(clutter, box)
            inside = ((np.abs(local[:, 0]) < box[3] / 2 + 0.29) & (np.abs(local[:, 1]) < box[4] / 2 + 0.29)
                      & (local[:, 2] > -0.29) & (local[:, 2] < box[5] + 0.29))
            assert not inside.any()
    assert checked > 50


def test_points_with_noise_lie_within_five_sigma_of_their_box():
    profile, frames = _frames("vod", 6, 5)
    sensor = profile.sensor
    for frame in frames:
        for _, _, local, rng, box in _object_points(profile, frame):
            sigma = np.sqrt(sensor.range_std ** 2 + (rng * math.radians(sensor.azimuth_std)) ** 2
                            + (rng * math.radians(sensor.elevation_std)) ** 2)
            margin = 5 * sigma
            assert np.all(np.abs(local[:, 0]) <= box[3] / 2 + margin)
            assert np.all(np.abs(local[:, 1]) <= box[4] / 2 + margin)
            assert np.all((local[:, 2] >= -margin) & (local[:, 2] <= box[5] + margin))


def test_expected_counts_fall_with_range_within_the_vod_ranges():
    profile = get_profile("vod")
    names = [c.name for c in profile.classes]
    r = np.linspace(3.0, 52.0, 50)
    car = expected_object_returns(r, [names.index("Car")] * len(r), profile)
    ped = expected_object_returns(r, [names.index("Pedestrian")] * len(r), profile)
    assert np.all(np.diff(car) <= 0) and np.all(np.diff(ped) <= 0) and car[-1] < car[0] and ped[-1] < ped[0]
    assert 3.0 <= car.min() and car.max() <= 30.0  # a VoD car: 3 to 30 points per scan
    assert 1.0 <= ped.min() and ped.max() <= 5.0  # a pedestrian: 1 to 5
    np.testing.assert_allclose(car[10], min(25.0 * 10.0 / r[10], 30.0))


def test_realised_counts_by_range_and_scans():
    profile, single = _frames("vod", 60, 1)
    _, multi = _frames("vod", 60, 5)
    near, far, ratio = [], [], []
    for f1, f5 in zip(single, multi):
        scene = f1.scene
        dist = np.hypot(scene.boxes[:, 0], scene.boxes[:, 1])
        count1 = np.bincount(f1.point_object[f1.point_object >= 0], minlength=len(dist))
        count5 = np.bincount(f5.point_object[f5.point_object >= 0], minlength=len(dist))
        cars = (scene.names == "Car") & (scene.occluded == 0)
        near += list(count1[cars & (dist < 15)])
        far += list(count1[cars & (dist > 35)])
        ratio.append((count5[cars].sum(), count1[cars].sum()))
    assert np.mean(near) > 3 * np.mean(far) and np.mean(far) >= 2.0
    total5, total1 = np.sum(ratio, axis=0)
    assert 3.0 <= total5 / total1 <= 5.5  # 5 scans: about 3-5x the points of one


def test_radial_velocities_follow_object_and_ego_motion():
    profile, frames = _frames("vod", 20, 5)
    residual, static = [], []
    for frame in frames:
        p = frame.points.astype(np.float64)
        sensor = np.zeros((len(p), 3))
        sensor[:, 0] = -frame.scene.ego_speed * frame.point_scan * profile.sensor.scan_period
        ray = p[:, :3] - sensor
        r_hat = ray / np.linalg.norm(ray, axis=1, keepdims=True)
        obj = frame.point_object
        truth = np.where(obj[:, None] >= 0, frame.scene.velocity[np.maximum(obj, 0)], 0.0)
        compensated = (truth * r_hat).sum(1)
        # uncompensated = compensated - v_ego * r_hat_x, for every point and scan
        np.testing.assert_allclose(p[:, 4], p[:, 5] - frame.scene.ego_speed * r_hat[:, 0], atol=2e-4)
        residual += list((p[:, 5] - compensated)[obj >= 0])
        static += list(p[obj < 0, 5])
    residual, static = np.array(residual), np.array(static)
    assert abs(residual.mean()) < 0.05 and residual.std() < 0.4
    assert np.mean(np.abs(static) < 5 * profile.sensor.velocity_std) > 0.9


def test_rcs_depends_on_the_class():
    _, frames = _frames("vod", 30, 1)
    rcs = {name: [] for name in ("Car", "Pedestrian")}
    for frame in frames:
        hit = frame.point_object >= 0
        names = frame.scene.names[frame.point_object[hit]]
        for name in rcs:
            rcs[name] += list(frame.points[hit, 3][names == name])
    assert np.mean(rcs["Car"]) > np.mean(rcs["Pedestrian"]) + 5.0
