"""radar_ground_truth: the one conversion of label lines to radar-frame ground truth (DontCare left out)."""
import math

import numpy as np

from rgd3d_plugin.datasets.ground_truth import radar_ground_truth

# Radar (x forward, y left, z up) -> camera (x right, y down, z forward): camera = (-y, -z, x).
TR = np.array([[0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
CALIB = dict(P2=np.eye(4), R0_rect=np.eye(4), Tr_velo_to_cam=TR)


def _annos(names, locations, dims_lhw, rotations):
    return dict(name=np.array(names), location=np.array(locations, dtype=np.float64).reshape(-1, 3),
                dimensions=np.array(dims_lhw, dtype=np.float64).reshape(-1, 3),
                rotation_y=np.array(rotations, dtype=np.float64))


def test_hand_computed_boxes_without_dontcare():
    annos = _annos(["DontCare", "Car", "Cyclist"], [[0, 0, 0], [1.0, 2.0, 10.0], [-3.0, 1.0, 20.0]],
                   [[1, 1, 1], [4.0, 1.5, 2.0], [1.8, 1.7, 0.6]], [0.0, 0.0, math.pi / 2])
    boxes, names = radar_ground_truth(annos, CALIB)
    assert names.tolist() == ["Car", "Cyclist"]
    # Car: camera (1, 2, 10) -> radar (10, -1, -2); (l, h, w) -> (dx, dy, dz) = (l, w, h); yaw = -ry - pi/2.
    np.testing.assert_allclose(boxes[0], [10.0, -1.0, -2.0, 4.0, 2.0, 1.5, -math.pi / 2], atol=1e-12)
    # Cyclist: ry = pi/2 -> yaw = -pi, which wraps to [-pi, pi) as -pi.
    np.testing.assert_allclose(boxes[1], [20.0, 3.0, -1.0, 1.8, 0.6, 1.7, -math.pi], atol=1e-12)
    assert boxes.dtype == np.float64


def test_frames_without_objects_give_empty_boxes():
    for annos in (_annos([], [], [], []), _annos(["DontCare"], [[1, 2, 3]], [[1, 1, 1]], [0.0])):
        boxes, names = radar_ground_truth(annos, CALIB)
        assert boxes.shape == (0, 7) and names.shape == (0,)
