"""Real radar frames (../shared/data) as mmdet3d inputs: points, ground truth and mmdet3d info files.

Read with plain numpy from the KITTI-layout files, independent of the plugin's dataset code; the ground truth
goes to the radar ("LiDAR") frame with mmdet3d's own box conversion, exactly as its KittiDataset does.
"""
import pathlib
import pickle
from typing import Dict, List, Sequence, Tuple

import numpy as np
import torch

VOD_RANGE = [0.0, -25.6, -3.0, 51.2, 25.6, 2.0]  # the plugin's VoD configs
TJ4D_RANGE = [0.0, -39.68, -4.0, 69.12, 39.68, 2.0]  # the plugin's TJ4D configs
VOD_POINT_DIMS, TJ4D_POINT_DIMS = 7, 8
TJ4D_IMAGE_SHAPE = (960, 1280)  # TJ4DRadSet ships no images; (H, W) consistent with its P2


def vod_frame_paths(vod_example: pathlib.Path) -> List[pathlib.Path]:
    return sorted((vod_example / "radar" / "training" / "velodyne").glob("*.bin"))


def tj4d_frame_paths(tj4d_sample: pathlib.Path) -> List[pathlib.Path]:
    return sorted((tj4d_sample / "training" / "velodyne").glob("*.bin"))


def read_points(path: pathlib.Path, dims: int, point_cloud_range: Sequence[float]) -> torch.Tensor:
    """[N, dims] float32 points strictly inside the range (what a range filter leaves)."""
    points = np.fromfile(path, dtype=np.float32).reshape(-1, dims)
    lo, hi = np.asarray(point_cloud_range[:3]), np.asarray(point_cloud_range[3:])
    return torch.from_numpy(points[((points[:, :3] > lo) & (points[:, :3] < hi)).all(1)].copy())


def read_calib(path: pathlib.Path) -> Dict[str, np.ndarray]:
    """P2 and lidar2cam = R0_rect @ Tr_velo_to_cam as float64 4x4 matrices (mmdet3d's `cam2img`, `lidar2cam`)."""
    rows = {}
    for line in path.read_text().splitlines():
        key, _, values = line.partition(":")
        if values.strip():
            rows[key.strip()] = np.array([float(v) for v in values.split()])
    p2, r0, tr = np.eye(4), np.eye(4), np.eye(4)
    p2[:3] = rows["P2"].reshape(3, 4)
    r0[:3, :3] = rows["R0_rect"].reshape(3, 3)
    tr[:3] = rows["Tr_velo_to_cam"].reshape(3, 4)
    return dict(cam2img=p2, lidar2cam=r0 @ tr)


def read_labels(path: pathlib.Path, classes: Sequence[str]) -> List[dict]:
    """The label lines of `classes`, as mmdet3d info instances (camera-frame `bbox_3d` = x, y, z, l, h, w, ry)."""
    instances = []
    for line in path.read_text().splitlines():
        v = line.split()
        if not v or v[0] not in classes:
            continue
        h, w, length = (float(x) for x in v[8:11])
        instances.append(dict(
            bbox=[float(x) for x in v[4:8]], bbox_label=classes.index(v[0]),
            bbox_3d=[float(v[11]), float(v[12]), float(v[13]), length, h, w, float(v[14])],
            bbox_label_3d=classes.index(v[0]), truncated=float(v[1]), occluded=int(float(v[2])),
            alpha=float(v[3]), score=0.0, difficulty=0))
    return instances


def lidar_boxes(instances: List[dict], lidar2cam: np.ndarray, box_dim: int = 7):
    """mmdet3d LiDARInstance3DBoxes of the instances (bottom centre), with zero velocity when box_dim is 9."""
    from mmdet3d.structures import Box3DMode, CameraInstance3DBoxes, LiDARInstance3DBoxes

    cam = CameraInstance3DBoxes(np.array([i["bbox_3d"] for i in instances], dtype=np.float32).reshape(-1, 7))
    lidar = cam.convert_to(Box3DMode.LIDAR, np.linalg.inv(lidar2cam))
    tensor = torch.cat([lidar.tensor, lidar.tensor.new_zeros(len(lidar), box_dim - 7)], dim=1)
    return LiDARInstance3DBoxes(tensor, box_dim=box_dim)


def mmdet3d_batch(paths: Sequence[pathlib.Path], dims: int, point_cloud_range: Sequence[float],
                  classes: Sequence[str], class_ids: Sequence[int], box_dim: int = 7) -> dict:
    """A collated batch as mmdet3d's loader gives it: dict(inputs=dict(points=[...]), data_samples=[...]).

    Args:
        paths: the frames' .bin files (calib/ and label_2/ are their siblings).
        classes: the label names kept; `class_ids[i]` is the model's label of `classes[i]`.
        box_dim: 7, or 9 for models that regress velocity (zero velocity targets).
    """
    from mmdet3d.structures import Det3DDataSample, LiDARInstance3DBoxes
    from mmengine.structures import InstanceData

    points, samples = [], []
    for index, path in enumerate(paths):
        root = path.parent.parent
        calib = read_calib(root / "calib" / f"{path.stem}.txt")
        instances = read_labels(root / "label_2" / f"{path.stem}.txt", classes)
        sample = Det3DDataSample(metainfo=dict(sample_idx=index, lidar_path=str(path), box_type_3d=LiDARInstance3DBoxes,
                                               lidar2cam=calib["lidar2cam"], cam2img=calib["cam2img"]))
        sample.gt_instances_3d = InstanceData(
            bboxes_3d=lidar_boxes(instances, calib["lidar2cam"], box_dim),
            labels_3d=torch.tensor([class_ids[i["bbox_label_3d"]] for i in instances], dtype=torch.long))
        points.append(read_points(path, dims, point_cloud_range))
        samples.append(sample)
    return dict(inputs=dict(points=points), data_samples=samples)


def write_kitti_infos(paths: Sequence[pathlib.Path], dims: int, classes: Sequence[str],
                      image_shape: Tuple[int, int], out: pathlib.Path) -> pathlib.Path:
    """Writes an mmdet3d 1.x KITTI info file (the format of its create_data tool) for the frames.

    `sample_idx` is the frame's position in the list: mmdet3d's KittiMetric indexes the infos with it.
    `lidar_path` is the file name under the dataset's `data_prefix['pts']`.
    """
    data_list = []
    for index, path in enumerate(paths):
        root = path.parent.parent
        calib = read_calib(root / "calib" / f"{path.stem}.txt")
        data_list.append(dict(
            sample_idx=index,
            images=dict(CAM2=dict(img_path=f"{path.stem}.png", height=image_shape[0], width=image_shape[1],
                                  cam2img=calib["cam2img"].tolist(), lidar2cam=calib["lidar2cam"].tolist(),
                                  lidar2img=(calib["cam2img"] @ calib["lidar2cam"]).tolist())),
            lidar_points=dict(num_pts_feats=dims, lidar_path=path.name),
            instances=read_labels(root / "label_2" / f"{path.stem}.txt", classes)))
    metainfo = dict(categories={name: i for i, name in enumerate(classes)}, dataset="kitti", info_version="1.1")
    with open(out, "wb") as f:
        pickle.dump(dict(metainfo=metainfo, data_list=data_list), f)
    return out
