"""Writes a synthetic dataset in the on-disk layout the real one ships (see docs/datasets.md).

VoD (`--radar-scans K`):
    OUT/radar/ImageSets/{train,val,test}.txt
    OUT/radar/training/{velodyne/%05d.bin, calib/%05d.txt, label_2/%05d.txt, image_2/%05d.jpg}
    and for K = 3 or 5 the same under OUT/radar_K_scans/ with the accumulated clouds; radar/ then
    holds the same frames' current scans (the time == 0 rows of the accumulated cloud).
TJ4D:
    OUT/ImageSets/{train,test}.txt
    OUT/training/{velodyne/%06d.bin, calib/%06d.txt, label_2/%06d.txt}   (no images, as released)
The splits are contiguous (train first, then val / test), VoD's test split (unlabelled in the
release) is empty. No lidar or pose files: the preparation needs neither.
"""
import os
import pathlib
from collections import Counter
from typing import Dict, List, Optional, Union

import numpy as np

from ..kitti_io import write_points
from .calibration import load_calibration
from .frame import frame_rng, generate_frame
from .images import grey_jpeg
from .labels import label_lines
from .profiles import get_profile

_SCANS = {"vod": (1, 3, 5), "tj4d": (1,)}


def _check_args(fmt: str, num_frames, seed, radar_scans, val_fraction) -> None:
    if fmt not in _SCANS:
        raise ValueError(f"format must be one of {sorted(_SCANS)}, got {fmt!r}")
    for name, value in (("frames", num_frames), ("seed", seed), ("radar_scans", radar_scans)):
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool):
            raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    if num_frames < 1:
        raise ValueError(f"frames must be >= 1, got {num_frames}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    if radar_scans not in _SCANS[fmt]:
        raise ValueError(f"radar_scans for {fmt} must be one of {_SCANS[fmt]}, got {radar_scans}")
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must lie in [0, 1), got {val_fraction}")


def sensor_folders(fmt: str, radar_scans: int) -> List[str]:
    """Folders (relative to the output root) that receive a copy of the frames."""
    if fmt == "tj4d":
        return [""]
    return ["radar"] + ([f"radar_{radar_scans}_scans"] if radar_scans > 1 else [])


def split_ids(fmt: str, ids: List[str], val_fraction: float) -> Dict[str, List[str]]:
    """Contiguous splits: VoD train / val / test (empty), TJ4D train / test (the authors evaluate on test)."""
    num_val = int(round(len(ids) * val_fraction))
    train, held_out = ids[:len(ids) - num_val], ids[len(ids) - num_val:]
    return dict(train=train, val=held_out, test=[]) if fmt == "vod" else dict(train=train, test=held_out)


def generate_dataset(fmt: str, out_dir, num_frames: int, seed: int, radar_scans: int = 1,
                     val_fraction: float = 0.2, calib_file: Optional[Union[str, os.PathLike]] = None,
                     noise: float = 1.0) -> dict:
    """Generates and writes `num_frames` frames.

    Args:
        fmt: 'vod' or 'tj4d'.
        out_dir: the dataset root to write (created; existing frames with the same ids are replaced).
        num_frames: number of labelled frames.
        seed: non-negative seed; frame i depends only on (seed, i).
        radar_scans: scans accumulated per cloud (VoD 1, 3 or 5; TJ4D 1).
        val_fraction: share of the frames in the held-out split (VoD val, TJ4D test).
        calib_file: the KITTI calibration file every frame copies (the tools pass the real sample file,
            `profile.calib_sample` under the shared data folder); None: the profile's typed values.
        noise: scale of the position noise.

    Returns:
        dict(frames, points (per folder), objects (per class name), splits (name -> count)).
    """
    _check_args(fmt, num_frames, seed, radar_scans, val_fraction)
    profile = get_profile(fmt)
    calib_bytes, calib = load_calibration(profile, calib_file)
    root = pathlib.Path(out_dir)
    folders = sensor_folders(fmt, radar_scans)
    image = grey_jpeg(*profile.image_shape) if fmt == "vod" else None
    ids = [f"{i:0{profile.id_digits}d}" for i in range(num_frames)]
    points_per_folder = Counter()
    objects = Counter()
    for index, frame_id in enumerate(ids):
        rng = frame_rng(seed, index)
        frame = generate_frame(profile, calib, rng, num_scans=radar_scans, noise=noise)
        lines = label_lines(frame.scene, profile, calib, rng)
        objects.update(line.split(" ", 1)[0] for line in lines)
        for folder in folders:
            training = root / folder / "training"
            points = frame.points[frame.point_scan == 0] if folder == "radar" else frame.points
            points_per_folder[folder or "."] += len(points)
            write_points(str(training / "velodyne" / f"{frame_id}.bin"), points)
            files = [("calib", "txt", calib_bytes), ("label_2", "txt", "".join(f"{x}\n" for x in lines).encode())]
            if image is not None:
                files.append(("image_2", "jpg", image))
            for kind, ext, content in files:
                os.makedirs(training / kind, exist_ok=True)
                (training / kind / f"{frame_id}.{ext}").write_bytes(content)
    splits = split_ids(fmt, ids, val_fraction)
    for folder in folders:
        os.makedirs(root / folder / "ImageSets", exist_ok=True)
        for name, members in splits.items():
            (root / folder / "ImageSets" / f"{name}.txt").write_text("".join(f"{i}\n" for i in members))
    return dict(frames=num_frames, points=dict(points_per_folder), objects=dict(objects),
                splits={k: len(v) for k, v in splits.items()})
