"""The base of VoDDataset and TJ4DDataset: info files from tools/create_data.py -> pipeline inputs."""
import os
from typing import Callable, List, Optional, Sequence, Tuple, Union

import mmengine
import numpy as np
from mmengine.dataset import BaseDataset

from ..registry import TRANSFORMS
from .ground_truth import radar_ground_truth


class KittiRadarDataset(BaseDataset):
    """Frames of a KITTI-layout radar dataset, read from an info file of `tools/create_data.py`.

    Each data info handed to the pipeline holds `sample_idx` (the frame id string), `lidar_path`,
    `num_pts_feats`, `calib` (4x4 float64 `P2`, `R0_rect`, `Tr_velo_to_cam`), `image_shape` (H, W),
    `ann_info` (`gt_bboxes_3d` [M, 7] float32 radar frame, `gt_labels_3d` [M] int64, -1 for classes
    not in `metainfo['classes']`, DontCare removed) and, in test mode, `eval_ann_info` (the raw
    camera-frame annos, every line). In training, a frame whose pipeline leaves no ground truth is
    replaced by a random other frame when `filter_empty_gt` (mmdet3d's behaviour, ref §5).

    Args:
        ann_file: the info .pkl, relative to `data_root` unless absolute.
        data_root: the folder that the info file's paths are relative to (create_data's --out-dir).
        pipeline: transform configs (built from this package's TRANSFORMS) or callables.
        test_mode: evaluation mode: no resampling, `eval_ann_info` kept.
        filter_empty_gt: resample training frames left without ground truth.
        metainfo: overrides, e.g. dict(classes=[...]).
        indices, serialize_data, lazy_init, max_refetch: as for mmengine's BaseDataset. Its other
            arguments are not taken (an unknown keyword argument raises TypeError naming it): the info
            file's paths are relative to `data_root` (no `data_prefix`) and `filter_empty_gt` is the
            filter (BaseDataset ignores `filter_cfg`).
    """

    # The dataset's facts, read by the info builder, the synthetic generator and apis/ (DATASETS.get(name)):
    METAINFO: dict = dict(classes=())  # the detected classes, in label order
    DATASET: str = ""  # the `dataset` key create_data writes into the info file's metainfo
    POINT_FEATURES: Tuple[str, ...] = ()  # the float32 columns of the point files, in order (ref §3)
    IMAGE_SHAPE: Tuple[int, int] = (0, 0)  # (H, W) of the camera image, for a copy without images

    def __init__(self, ann_file: str, data_root: str = "", pipeline: Sequence[Union[dict, Callable]] = (),
                 test_mode: bool = False, filter_empty_gt: bool = True, metainfo: Optional[dict] = None,
                 indices: Optional[Union[int, Sequence[int]]] = None, serialize_data: bool = True,
                 lazy_init: bool = False, max_refetch: int = 1000) -> None:
        self.filter_empty_gt = filter_empty_gt
        built = [TRANSFORMS.build(t) if isinstance(t, dict) else t for t in pipeline]
        super().__init__(ann_file=ann_file, metainfo=metainfo, data_root=data_root, data_prefix=dict(),
                         pipeline=built, test_mode=test_mode, indices=indices, serialize_data=serialize_data,
                         lazy_init=lazy_init, max_refetch=max_refetch)

    def load_data_list(self) -> List[dict]:
        if not os.path.isfile(self.ann_file):
            raise FileNotFoundError(f"info file not found: {self.ann_file} (create it with tools/create_data.py)")
        content = mmengine.load(self.ann_file)
        if not isinstance(content, dict) or not {"metainfo", "data_list"} <= set(content):
            raise ValueError(f"{self.ann_file}: not an info file of tools/create_data.py "
                             f"(needs a dict with 'metainfo' and 'data_list')")
        file_meta = content["metainfo"]
        if file_meta.get("dataset") != self.DATASET:
            raise ValueError(f"{self.ann_file}: made for dataset '{file_meta.get('dataset')}', "
                             f"but {type(self).__name__} reads '{self.DATASET}' info files")
        for key, value in file_meta.items():
            self._metainfo.setdefault(key, value)
        self._cat2label = {name: i for i, name in enumerate(self._metainfo["classes"])}
        data_list = [self.parse_data_info(raw) for raw in content["data_list"]]
        self._check_files(data_list, file_meta)
        return data_list

    def _check_files(self, data_list: List[dict], file_meta: dict) -> None:
        """All point files must exist under data_root: an info file of another root fails here."""
        missing = [d["lidar_path"] for d in data_list if not os.path.isfile(d["lidar_path"])]
        if missing:
            raise FileNotFoundError(
                f"{self.ann_file}: {len(missing)} of {len(data_list)} point files are missing under "
                f"data_root '{self.data_root}' (first: {missing[0]}); the info file was made from "
                f"'{file_meta.get('source_root')}': pass the data_root it was written to (create_data's "
                f"--out-dir) or rerun tools/create_data.py for this root")

    def parse_data_info(self, raw: dict) -> dict:
        """One info record -> the dict the pipeline starts from."""
        info = dict(
            frame_id=str(raw["sample_idx"]),
            lidar_path=os.path.join(self.data_root, raw["lidar_points"]["lidar_path"]),
            num_pts_feats=int(raw["lidar_points"]["num_pts_feats"]),
            calib=raw["calib"],
            image_shape=tuple(raw["image"]["image_shape"]))
        annos = raw.get("annos")
        if annos is not None:
            info["ann_info"] = self._ann_info(annos, raw["calib"])
            if self.test_mode:
                info["eval_ann_info"] = annos
        return info

    def _ann_info(self, annos: dict, calib: dict) -> dict:
        """Camera-frame label lines -> radar-frame boxes and class indices (DontCare removed)."""
        boxes, names = radar_ground_truth(annos, calib)
        labels = np.array([self._cat2label.get(n, -1) for n in names], dtype=np.int64)
        return dict(gt_bboxes_3d=boxes.astype(np.float32), gt_labels_3d=labels, gt_names=names)

    def get_data_info(self, idx: int) -> dict:
        info = super().get_data_info(idx)
        info["dataset_index"] = info["sample_idx"]  # mmengine writes the list index here
        info["sample_idx"] = info.pop("frame_id")
        return info

    def prepare_data(self, idx: int) -> Optional[dict]:
        data = super().prepare_data(idx)
        if self.test_mode or not self.filter_empty_gt:
            return data
        if data is None:
            return None
        sample = data.get("data_samples")  # packed, or still a raw results dict
        num_gt = len(sample.gt_instances_3d) if sample is not None else len(data.get("gt_labels_3d", ()))
        return data if num_gt else None  # None: BaseDataset.__getitem__ draws another frame
