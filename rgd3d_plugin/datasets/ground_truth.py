"""The ground truth of a frame as the models see it: its labelled objects as radar-frame boxes."""
from typing import Dict, Tuple

import numpy as np

from ..structures.boxes import camera_to_radar_boxes


def radar_ground_truth(annos: Dict[str, np.ndarray], calib: Dict[str, np.ndarray]) -> Tuple[np.ndarray, np.ndarray]:
    """A frame's KITTI annotations (camera frame) as radar-frame boxes, DontCare lines left out.

    Args:
        annos: `kitti_io.read_label`'s dict (`name`, `location` [M, 3], `dimensions` [M, 3] (l, h, w),
            `rotation_y` [M], ...), e.g. a data sample's `eval_ann_info`.
        calib: `kitti_io.read_calib`'s 4x4 matrices (`R0_rect`, `Tr_velo_to_cam`).

    Returns:
        (boxes [K, 7] float64 (x, y, z_bottom, dx, dy, dz, yaw), names [K]) for the K non-DontCare lines.
    """
    names = np.asarray(annos["name"])
    keep = names != "DontCare"
    if not keep.any():
        return np.zeros((0, 7)), names[keep]
    boxes = camera_to_radar_boxes(np.asarray(annos["location"])[keep], np.asarray(annos["dimensions"])[keep],
                                  np.asarray(annos["rotation_y"])[keep], calib)
    return boxes, names[keep]
