"""Random KITTI-format ground truth and detections, for evaluator tests and benchmarks.

Frames look like VoD validation frames: about 20 labelled objects each (the three evaluated classes,
other VoD classes and DontCare), camera-frame boxes up to 50 m ahead, 2D boxes from a pinhole
camera (so the 40-pixel rule bites at a realistic range), and detections that are jittered copies
of the objects (some with a wrong class), misses and false positives, with random scores.
"""
from typing import Dict, List, Tuple

import numpy as np

# (name, share, (l, h, w) in metres)
_CLASSES = (("Car", 0.3, (4.2, 1.6, 1.8)), ("Pedestrian", 0.25, (0.6, 1.7, 0.6)),
            ("Cyclist", 0.15, (1.8, 1.6, 0.7)), ("rider", 0.1, (0.7, 1.6, 0.6)),
            ("bicycle", 0.1, (1.8, 1.0, 0.6)), ("DontCare", 0.05, (-1.0, -1.0, -1.0)),
            ("Van", 0.05, (5.0, 2.0, 2.0)))
_DETECTED = ("Car", "Pedestrian", "Cyclist")
_FOCAL, _CX, _CY = 1000.0, 960.0, 600.0  # a VoD-like 1936 x 1216 camera


def _image_box(loc: np.ndarray, dims: np.ndarray) -> np.ndarray:
    """2D box of an upright box seen by a pinhole camera, from its centre's depth (approximate)."""
    x, y, z = loc[:, 0], loc[:, 1], np.maximum(loc[:, 2], 1.0)
    half = 0.5 * np.maximum(dims[:, 0], dims[:, 2])
    u1, u2 = _CX + _FOCAL * (x - half) / z, _CX + _FOCAL * (x + half) / z
    v1, v2 = _CY + _FOCAL * (y - dims[:, 1]) / z, _CY + _FOCAL * y / z
    return np.stack([u1, v1, u2, v2], axis=1)


def _objects(rng: np.random.Generator, n: int) -> Dict[str, np.ndarray]:
    share = np.array([c[1] for c in _CLASSES])
    kind = rng.choice(len(_CLASSES), size=n, p=share / share.sum())
    base = np.array([c[2] for c in _CLASSES])[kind]
    dims = np.where(base > 0, base * rng.uniform(0.85, 1.15, size=(n, 3)), base)
    loc = np.stack([rng.uniform(-12, 12, n), rng.uniform(1.0, 2.0, n), rng.uniform(2, 50, n)], axis=1)
    dont_care = kind == 5
    loc[dont_care] = -1000.0
    bbox = _image_box(loc, np.abs(dims))
    bbox[dont_care] = rng.uniform(0, 500, size=(int(dont_care.sum()), 1)) + [0, 0, 60, 60]
    ry = np.where(dont_care, -10.0, rng.uniform(-np.pi, np.pi, n))
    return dict(name=np.array([_CLASSES[k][0] for k in kind]), truncated=np.zeros(n),
                occluded=rng.integers(0, 3, n), alpha=np.where(dont_care, -10.0, 0.0), bbox=bbox,
                dimensions=dims, location=loc, rotation_y=ry, score=np.zeros(n))


def _detections(rng: np.random.Generator, gt: Dict[str, np.ndarray], num_fp: int) -> Dict[str, np.ndarray]:
    seen = np.flatnonzero(np.isin(gt["name"], _DETECTED) & (rng.random(len(gt["name"])) < 0.8))
    n = len(seen) + num_fp
    name = np.concatenate([gt["name"][seen], rng.choice(_DETECTED, num_fp)])
    flip = rng.random(n) < 0.05  # a wrong class now and then
    name[flip] = rng.choice(_DETECTED, int(flip.sum()))
    base = np.array([c[2] for c in _CLASSES if c[0] in _DETECTED])[[_DETECTED.index(s) for s in name[len(seen):]]]
    dims = np.concatenate([gt["dimensions"][seen], base.reshape(-1, 3)]) * rng.uniform(0.85, 1.15, (n, 3))
    fp_loc = np.stack([rng.uniform(-12, 12, num_fp), rng.uniform(1.0, 2.0, num_fp), rng.uniform(2, 50, num_fp)], 1)
    loc = np.concatenate([gt["location"][seen], fp_loc]) + rng.normal(0, [0.3, 0.1, 0.3], (n, 3))
    ry = np.concatenate([gt["rotation_y"][seen], rng.uniform(-np.pi, np.pi, num_fp)]) + rng.normal(0, 0.1, n)
    return dict(name=name, truncated=np.zeros(n), occluded=np.zeros(n, dtype=np.int64), alpha=np.zeros(n),
                bbox=_image_box(loc, dims), dimensions=dims, location=loc, rotation_y=ry,
                score=rng.random(n))


def make_synthetic_annos(num_frames: int, objects_per_frame: float = 20.0, fp_per_frame: float = 5.0,
                         seed: int = 0) -> Tuple[List[Dict[str, np.ndarray]], List[Dict[str, np.ndarray]]]:
    """Random ground truth and detections.

    Args:
        num_frames: number of frames.
        objects_per_frame: mean labelled objects per frame (Poisson).
        fp_per_frame: mean unmatched detections per frame (Poisson).
        seed: random seed.

    Returns:
        (gt_annos, dt_annos), lists of per-frame KITTI dicts (see `kitti_eval`).
    """
    rng = np.random.default_rng(seed)
    gt = [_objects(rng, int(rng.poisson(objects_per_frame))) for _ in range(num_frames)]
    dt = [_detections(rng, g, int(rng.poisson(fp_per_frame))) for g in gt]
    return gt, dt
