"""Global augmentations that move points and boxes together: rotation / scaling / translation, flips."""
from typing import Sequence, Union

import numpy as np

from ...registry import TRANSFORMS


def _boxes(results: dict) -> np.ndarray:
    return results.get("gt_bboxes_3d", np.zeros((0, 7), dtype=np.float32))


@TRANSFORMS.register_module()
class GlobalRotScaleTrans:
    """Rotates about z, scales, then translates the points' xyz and the boxes (ref §5).

    Rotation by theta ~ U(rot_range) is counter-clockwise seen from above: (x, y) -> R(theta) (x, y)
    and yaw -> yaw + theta. Scaling s ~ U(scale_ratio_range) multiplies xyz and the box sizes;
    the translation t ~ N(0, translation_std) per axis moves xyz and the box centres. The other
    point columns (velocities, angles, range) are left unchanged, as the authors' version.
    Records `pcd_rotation_angle`, `pcd_scale_factor` and `pcd_trans`.

    Args:
        rot_range: (min, max) radians, or a number r for (-r, r).
        scale_ratio_range: (min, max) scale factors.
        translation_std: per-axis standard deviations in metres.
    """

    def __init__(self, rot_range: Union[float, Sequence[float]] = (-0.78539816, 0.78539816),
                 scale_ratio_range: Sequence[float] = (0.95, 1.05),
                 translation_std: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        if np.isscalar(rot_range):
            rot_range = (-abs(rot_range), abs(rot_range))
        self.rot_range = tuple(float(v) for v in rot_range)
        self.scale_ratio_range = tuple(float(v) for v in scale_ratio_range)
        self.translation_std = np.broadcast_to(np.asarray(translation_std, dtype=np.float64), (3,)).copy()
        if len(self.rot_range) != 2 or self.rot_range[0] > self.rot_range[1]:
            raise ValueError(f"rot_range must be (min, max), got {rot_range}")
        if len(self.scale_ratio_range) != 2 or not 0 < self.scale_ratio_range[0] <= self.scale_ratio_range[1]:
            raise ValueError(f"scale_ratio_range must be (min, max) with 0 < min <= max, got {scale_ratio_range}")
        if np.any(self.translation_std < 0):
            raise ValueError(f"translation_std must be >= 0, got {translation_std}")

    def __call__(self, results: dict) -> dict:
        theta = np.random.uniform(*self.rot_range)
        scale = np.random.uniform(*self.scale_ratio_range)
        trans = np.random.normal(scale=self.translation_std)
        c, s = np.cos(theta), np.sin(theta)
        rot = np.array([[c, -s], [s, c]])

        points = results["points"].copy()
        xyz = points[:, :3].astype(np.float64)
        xyz[:, :2] = xyz[:, :2] @ rot.T
        points[:, :3] = xyz * scale + trans
        results["points"] = points

        boxes = _boxes(results).astype(np.float64)
        boxes[:, :2] = boxes[:, :2] @ rot.T
        boxes[:, 6] += theta
        boxes[:, :6] *= scale
        boxes[:, :3] += trans
        results["gt_bboxes_3d"] = boxes.astype(np.float32)
        results.update(pcd_rotation_angle=float(theta), pcd_scale_factor=float(scale), pcd_trans=trans)
        return results

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(rot_range={self.rot_range}, scale_ratio_range={self.scale_ratio_range}, "
                f"translation_std={self.translation_std.tolist()})")


@TRANSFORMS.register_module()
class RandomFlip3D:
    """Random BEV flips of points and boxes (ref §5).

    Horizontal: y -> -y, yaw -> -yaw. Vertical: x -> -x, yaw -> pi - yaw. Records
    `pcd_horizontal_flip` and `pcd_vertical_flip`.

    Args:
        flip_ratio_bev_horizontal: probability of the horizontal flip.
        flip_ratio_bev_vertical: probability of the vertical flip.
        sync_2d: must be False (there are no images in this pipeline); kept for config vocabulary.
    """

    def __init__(self, flip_ratio_bev_horizontal: float = 0.0, flip_ratio_bev_vertical: float = 0.0,
                 sync_2d: bool = False) -> None:
        for name, p in (("flip_ratio_bev_horizontal", flip_ratio_bev_horizontal),
                        ("flip_ratio_bev_vertical", flip_ratio_bev_vertical)):
            if not 0 <= p <= 1:
                raise ValueError(f"{name} must lie in [0, 1], got {p}")
        if sync_2d:
            raise ValueError("sync_2d=True needs an image flip; this pipeline has no images")
        self.flip_ratio_bev_horizontal = float(flip_ratio_bev_horizontal)
        self.flip_ratio_bev_vertical = float(flip_ratio_bev_vertical)

    def __call__(self, results: dict) -> dict:
        horizontal = bool(np.random.rand() < self.flip_ratio_bev_horizontal)
        vertical = bool(np.random.rand() < self.flip_ratio_bev_vertical)
        points = results["points"].copy()
        boxes = _boxes(results).copy()
        if horizontal:
            points[:, 1] = -points[:, 1]
            boxes[:, 1] = -boxes[:, 1]
            boxes[:, 6] = -boxes[:, 6]
        if vertical:
            points[:, 0] = -points[:, 0]
            boxes[:, 0] = -boxes[:, 0]
            boxes[:, 6] = np.pi - boxes[:, 6]
        results.update(points=points, gt_bboxes_3d=boxes, pcd_horizontal_flip=horizontal,
                       pcd_vertical_flip=vertical)
        return results

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(flip_ratio_bev_horizontal={self.flip_ratio_bev_horizontal}, "
                f"flip_ratio_bev_vertical={self.flip_ratio_bev_vertical})")
