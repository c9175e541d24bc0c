"""KITTI label lines of a scene, in the camera frame, through the shared box conversion.

Every box goes through `structures.boxes.radar_boxes_to_kitti_annos` (radar -> camera by ref §4,
2D box = the 8 corners projected with P2 and clipped to the image, alpha = ry - atan2(x, z)), and the
numbers are written with Python's shortest round-trip repr, so reading a line back and converting it
with `camera_to_radar_boxes` gives the scene's box to float64 precision.
Fields as each dataset fills them:
- truncated: VoD uses the column for other metadata (its docs: "not used for truncation"); its labels
  hold 1 for moving and 0 for parked or standing objects, which is what we write. TJ4D: 1 when the
  projected box is cut by the image border, else 0 (its labels hold 0/1).
- occluded: 0 / 1 / 2 from the share of the object's azimuth span hidden by nearer objects.
- alpha: VoD the observation angle; TJ4D 0, as all its labels.
- VoD lines end with a 16th column 1, TJ4D lines have 15 columns.
DontCare lines are `DontCare -1 -1 -10 x1 y1 x2 y2 -1 -1 -1 -1000 -1000 -1000 -10`.
"""
from typing import List

import numpy as np

from rgd3d_plugin.structures.boxes import radar_boxes_to_kitti_annos

from .profiles import DatasetProfile
from .scene import Scene

_NO_RANGE_LIMIT = (-1e9, -1e9, -1e9, 1e9, 1e9, 1e9)


def _number(value: float) -> str:
    return repr(float(value))


def _dontcare_lines(profile: DatasetProfile, rng: np.random.Generator) -> List[str]:
    """Random DontCare regions near the horizon (distant, unlabelled road users)."""
    height, width = profile.image_shape
    n = rng.poisson(profile.dontcare_mean)
    w = rng.uniform(15.0, 80.0, n)
    h = rng.uniform(12.0, 60.0, n)
    x1 = rng.uniform(0.0, width - w)
    y1 = rng.uniform(0.4 * height, 0.6 * height, n)
    tail = " 1" if profile.label_score else ""
    return [f"DontCare -1 -1 -10 {_number(a)} {_number(b)} {_number(a + c)} {_number(b + d)} "
            f"-1 -1 -1 -1000 -1000 -1000 -10{tail}" for a, b, c, d in zip(x1, y1, w, h)]


def label_lines(scene: Scene, profile: DatasetProfile, calib: dict, rng: np.random.Generator) -> List[str]:
    """The frame's label file lines (objects, then label-only boxes such as riders, then DontCare).

    Args:
        scene: the frame's scene (every box inside the image).
        profile: the dataset profile.
        calib: 4x4 `P2`, `R0_rect`, `Tr_velo_to_cam`.
        rng: the frame's generator (DontCare regions).

    Returns:
        Lines without newline characters.
    """
    boxes = np.concatenate([scene.boxes, scene.extra_boxes])
    names = np.concatenate([scene.names, scene.extra_names])
    moving = np.concatenate([scene.moving, scene.extra_moving])
    occluded = np.concatenate([scene.occluded, scene.extra_occluded])
    annos = radar_boxes_to_kitti_annos(boxes, np.ones(len(boxes)), np.arange(len(boxes)), list(names), calib,
                                       profile.image_shape, _NO_RANGE_LIMIT)
    if len(annos["name"]) != len(boxes):
        raise RuntimeError(f"{len(boxes) - len(annos['name'])} scene boxes fall outside the image")
    height, width = profile.image_shape
    bbox = annos["bbox"]
    if profile.name == "vod":
        truncated = moving.astype(int)
        alpha = annos["alpha"]
    else:
        truncated = ((bbox[:, 0] <= 0) | (bbox[:, 1] <= 0) | (bbox[:, 2] >= width) | (bbox[:, 3] >= height)).astype(int)
        alpha = np.zeros(len(boxes))
    lhw = annos["dimensions"]
    tail = " 1" if profile.label_score else ""
    lines = []
    for i, name in enumerate(annos["name"]):
        numbers = [alpha[i], *bbox[i], lhw[i, 1], lhw[i, 2], lhw[i, 0], *annos["location"][i], annos["rotation_y"][i]]
        lines.append(f"{name} {truncated[i]} {occluded[i]} " + " ".join(_number(v) for v in numbers) + tail)
    return lines + _dontcare_lines(profile, rng)
