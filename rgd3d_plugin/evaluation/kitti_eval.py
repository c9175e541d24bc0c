"""`kitti_eval`: AP of KITTI-format detections under one protocol ('vod', 'tj4d' or 'kitti')."""
from typing import Dict, Optional, Sequence

import numpy as np

from .annos import DT_KEYS, GT_KEYS, concat_annos
from .average_precision import interpolated_precision
from .matching import counts_at_thresholds, recall_thresholds, true_positive_scores
from .overlaps import frame_pair_overlaps
from .protocols import METRICS, get_protocol


def kitti_eval(gt_annos: Sequence[Dict], dt_annos: Sequence[Dict], classes: Optional[Sequence[str]] = None,
               protocol: str = "vod", **protocol_options) -> Dict:
    """Evaluates detections against ground truth, frame by frame, as the protocol's devkit does.

    Args:
        gt_annos: F per-frame KITTI annotation dicts (camera frame; every label line, DontCare
            included): `name [M]`, `truncated [M]`, `occluded [M]`, `bbox [M, 4]`,
            `dimensions [M, 3]` (l, h, w), `location [M, 3]` (bottom centre), `rotation_y [M]`.
        dt_annos: F per-frame detection dicts with the same fields (truncated and occluded may be
            left out) plus `score [M]`.
        classes: class names to evaluate (default: the protocol's).
        protocol: 'vod', 'tj4d' or 'kitti' (see protocols.py).
        **protocol_options: 'vod': `vod_devkit_1_0_3` (default False: the devkit repository's
            semantics; True: the 1.0.3 release, as the paper). 'tj4d': `tj4d_overall_map`, 'authors'
            (default: Car and Truck strict, Pedestrian and Cyclist loose, as the paper) or 'official'
            (Car and Pedestrian loose, Cyclist and Truck strict, as TJ4DRadSet's script).

    Returns:
        AP in percent. 'vod': `{'entire_area': {...}, 'roi': {...}}`, each with `<Class>_3d`,
        `<Class>_bev`, `mAP_3d`, `mAP_bev`. 'tj4d': `<Class>_<3d|bev>_<easy|moderate|hard>_<strict|loose>`
        and `mAP_<3d|bev>_<level>` (the overall mAP of `tj4d_overall_map`). 'kitti':
        `<Class>_<3d|bev>_<level>` and `mAP_<3d|bev>_<level>`.

    Raises:
        ValueError / TypeError: malformed annotations (the message names the frame and field),
            unknown protocol, option, option value or class.
    """
    proto = get_protocol(protocol, **protocol_options)
    classes = proto.check_classes(classes)
    gt = concat_annos(gt_annos, GT_KEYS, "gt_annos")
    dt = concat_annos(dt_annos, DT_KEYS, "dt_annos")
    if len(gt_annos) != len(dt_annos):
        raise ValueError(f"gt_annos and dt_annos must have one dict per frame each, "
                         f"got {len(gt_annos)} and {len(dt_annos)}")
    pairs = frame_pair_overlaps(gt, np.isin(gt.name_lower, proto.matchable_names(classes)), dt,
                                proto.dt_rotation_offset)

    ap = {}
    for level in proto.levels:
        for cls in classes:
            ign_gt, ign_dt = proto.flags(gt, dt, cls, level)
            num_gt = int((ign_gt == 0).sum())
            usable = (ign_gt[pairs.gt] != -1) & (ign_dt[pairs.dt] != -1)
            for metric in METRICS:
                iou = pairs.iou_3d if metric == "3d" else pairs.bev
                for tag, min_overlap in proto.overlaps[cls]:
                    e = usable & (iou > min_overlap)
                    eg, ed, ei = pairs.gt[e], pairs.dt[e], iou[e]
                    scores = true_positive_scores(eg, ed, gt.frame, ign_gt, ign_dt, dt.score)
                    thresholds = recall_thresholds(scores, num_gt)
                    tp, fp = counts_at_thresholds(eg, ed, ei, gt.frame, ign_gt, ign_dt, dt.score, thresholds)
                    ap[(cls, level, metric, tag)] = proto.ap(interpolated_precision(tp, fp))
    return proto.summarize(ap, classes)
