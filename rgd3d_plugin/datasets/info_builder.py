"""Info-file creation for VoD and TJ4DRadSet: layouts as shipped, FOV-cropped points, portable paths.

For each split file in `ImageSets/`, writes `<out_dir>/<prefix>_infos_<split>.pkl` (mmengine
format: `metainfo` + `data_list`) and, once per frame, the points inside the camera's field of view
to `<out_dir>/<radar folder>/{training,testing}/velodyne_reduced/<id>.bin` (what the authors train and test on,
ref §1). Paths in the info files are relative to `out_dir`, which is the dataset's `data_root`.
"""
import os
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import mmengine
from mmengine.logging import print_log
from mmengine.utils import track_iter_progress

from ..structures.points import camera_fov_mask
from .kitti_io import read_calib, read_image_shape, read_label, read_points, read_split, write_points
from .tj4d import TJ4DDataset
from .vod import VoDDataset

INFO_VERSION = 1
# The datasets' facts (point columns, default image shape), by the `dataset` name of their info files.
DATASET_CLASSES = {cls.DATASET: cls for cls in (VoDDataset, TJ4DDataset)}
VOD_RADAR_FOLDERS = {1: ("radar",), 3: ("radar_3_scans", "radar_3frames"), 5: ("radar_5_scans", "radar_5frames")}
_IMAGE_EXTENSIONS = (".jpg", ".png", ".jpeg")


@dataclass
class Layout:
    """Where one dataset copy keeps its files (absolute paths) and how its infos are named."""
    dataset: str
    root: str
    radar_folder: str  # relative to root: '' for TJ4D, e.g. 'radar_5_scans' for VoD
    velodyne_dir: str
    calib_dir: str
    label_dir: str
    image_dir: str
    imagesets_dir: str
    info_prefix: str


def _first_dir(candidates: Sequence[str], what: str) -> str:
    for path in candidates:
        if os.path.isdir(path):
            return path
    raise FileNotFoundError(f"no {what} folder; looked for: {', '.join(candidates)}")


def vod_layout(root: str, radar_scans: int = 5) -> Layout:
    """The VoD layout as shipped (`radar/`, `radar_3_scans/`, `radar_5_scans/`), or the authors'
    `radar_5frames` naming; calib, labels, images and ImageSets fall back to `radar/`."""
    if radar_scans not in VOD_RADAR_FOLDERS:
        raise ValueError(f"radar_scans must be one of {sorted(VOD_RADAR_FOLDERS)}, got {radar_scans}")
    names = VOD_RADAR_FOLDERS[radar_scans]
    folder = os.path.basename(_first_dir([os.path.join(root, n) for n in names], f"VoD {radar_scans}-scan radar"))

    def sub(kind: str, fallback: bool = True) -> str:
        folders = dict.fromkeys((folder, "radar") if fallback else (folder,))
        return _first_dir([os.path.join(root, f, "training", kind) for f in folders], f"VoD {kind}")

    def images() -> str:  # optional: a copy without images uses the default image shape
        try:
            return sub("image_2")
        except FileNotFoundError:
            return os.path.join(root, folder, "training", "image_2")

    imagesets = [os.path.join(root, f, "ImageSets") for f in dict.fromkeys((folder, "radar", "lidar"))]
    return Layout("vod", root, folder, sub("velodyne", fallback=False), sub("calib"), sub("label_2"),
                  image_dir=images(),
                  imagesets_dir=_first_dir(imagesets + [os.path.join(root, "ImageSets")], "VoD ImageSets"),
                  info_prefix=f"vod_{names[0]}")


def tj4d_layout(root: str) -> Layout:
    """The TJ4DRadSet layout as shipped: `training/{velodyne,calib,label_2,image_2}`, `ImageSets/`."""
    def sub(kind: str) -> str:
        return _first_dir([os.path.join(root, "training", kind)], f"TJ4DRadSet {kind}")

    return Layout("tj4d", root, "", sub("velodyne"), sub("calib"), sub("label_2"),
                  image_dir=os.path.join(root, "training", "image_2"),
                  imagesets_dir=_first_dir([os.path.join(root, "ImageSets")], "TJ4DRadSet ImageSets"),
                  info_prefix="tj4d")


def _in_part(folder: str, part: str) -> str:
    """`<...>/training/<kind>` moved to `<...>/<part>/<kind>`."""
    return os.path.join(os.path.dirname(os.path.dirname(folder)), part, os.path.basename(folder))


def _frame_part(layout: Layout, frame_id: str) -> str:
    """'training', or 'testing' for a frame that only `testing/` holds (VoD's unlabelled test split)."""
    calib_name = frame_id + ".txt"
    if not os.path.isfile(os.path.join(layout.calib_dir, calib_name)) and \
            os.path.isfile(os.path.join(_in_part(layout.calib_dir, "testing"), calib_name)):
        return "testing"
    return "training"


def _find_image(image_dir: str, frame_id: str) -> Optional[str]:
    for ext in _IMAGE_EXTENSIONS:
        path = os.path.join(image_dir, frame_id + ext)
        if os.path.isfile(path):
            return path
    return None


def _frame_info(layout: Layout, frame_id: str, out_dir: str, image_shape_default: Tuple[int, int]) -> dict:
    """Reads one frame, writes its FOV-cropped points and returns its info record."""
    part = _frame_part(layout, frame_id)
    calib = read_calib(os.path.join(_in_part(layout.calib_dir, part), frame_id + ".txt"))
    image_path = _find_image(_in_part(layout.image_dir, part), frame_id)
    image_shape = read_image_shape(image_path) if image_path else tuple(image_shape_default)
    num_features = len(DATASET_CLASSES[layout.dataset].POINT_FEATURES)
    points = read_points(os.path.join(_in_part(layout.velodyne_dir, part), frame_id + ".bin"), num_features)
    reduced = points[camera_fov_mask(points, calib, image_shape)]
    reduced_rel = os.path.join(layout.radar_folder, part, "velodyne_reduced", frame_id + ".bin")
    write_points(os.path.join(out_dir, reduced_rel), reduced)
    info = dict(
        sample_idx=frame_id,
        lidar_points=dict(lidar_path=reduced_rel, num_pts_feats=num_features,
                          num_points=len(reduced), num_points_uncropped=len(points)),
        image=dict(image_shape=tuple(int(v) for v in image_shape), image_shape_from_file=image_path is not None,
                   image_path=os.path.relpath(image_path, layout.root) if image_path else None),
        calib=calib)
    label_path = os.path.join(_in_part(layout.label_dir, part), frame_id + ".txt")
    if os.path.isfile(label_path):  # VoD's test split has no labels
        info["annos"] = read_label(label_path)
    return info


def create_infos(layout: Layout, out_dir: str, image_shape_default: Optional[Tuple[int, int]] = None,
                 progress: bool = True) -> Dict[str, str]:
    """Writes the info files of every split in the layout's ImageSets and the cropped points.

    Args:
        layout: from `vod_layout` or `tj4d_layout`.
        out_dir: where the infos and `velodyne_reduced/` go (the dataset's data_root).
        image_shape_default: (H, W) for frames without an image; the dataset's default if None.
        progress: show a progress bar.

    Returns:
        split name -> written info file path.
    """
    default = tuple(image_shape_default or DATASET_CLASSES[layout.dataset].IMAGE_SHAPE)
    splits = {os.path.splitext(name)[0]: read_split(os.path.join(layout.imagesets_dir, name))
              for name in sorted(os.listdir(layout.imagesets_dir)) if name.endswith(".txt")}
    if not splits:
        raise FileNotFoundError(f"{layout.imagesets_dir}: no split files (*.txt)")
    frame_ids: List[str] = list(dict.fromkeys(i for ids in splits.values() for i in ids))
    iterator = track_iter_progress(frame_ids) if progress else frame_ids
    infos = {i: _frame_info(layout, i, out_dir, default) for i in iterator}
    num_default = sum(not infos[i]["image"]["image_shape_from_file"] for i in frame_ids)
    if num_default:
        print_log(f"{num_default} of {len(frame_ids)} frames have no image in {layout.image_dir}; "
                  f"their image_shape is the {layout.dataset} default {default} (H, W)", logger="current")
    metainfo = dict(dataset=layout.dataset, info_version=INFO_VERSION, radar_folder=layout.radar_folder,
                    num_pts_feats=len(DATASET_CLASSES[layout.dataset].POINT_FEATURES), fov_cropped=True,
                    source_root=os.path.abspath(layout.root))
    written = {}
    for split, ids in splits.items():
        path = os.path.join(out_dir, f"{layout.info_prefix}_infos_{split}.pkl")
        mmengine.dump(dict(metainfo=dict(metainfo, split=split), data_list=[infos[i] for i in ids]), path)
        written[split] = path
    return written
