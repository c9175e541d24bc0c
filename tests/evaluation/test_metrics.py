"""VoDMetric / TJ4DMetric on real sample frames: keys, conversion, result files, empty frames, errors."""
import functools

import numpy as np
import pytest
import torch
from mmengine.evaluator import Evaluator
from mmengine.structures import InstanceData

from rgd3d_plugin.datasets.kitti_io import read_calib, read_label
from rgd3d_plugin.evaluation import TJ4DMetric, VoDMetric, kitti_eval
from rgd3d_plugin.registry import METRICS
from rgd3d_plugin.structures import Det3DDataSample
from rgd3d_plugin.structures.boxes import camera_to_radar_boxes
from tests.evaluation.reference import ap_r11, ap_sum41, iou_tables, precisions, tj4d_flags, vod_flags


def _sample(root, frame_id, classes, image_shape, keep=None):
    """A data sample whose predictions are the frame's labelled objects, converted to the radar frame."""
    gt = read_label(str(root / "label_2" / f"{frame_id}.txt"))
    calib = read_calib(str(root / "calib" / f"{frame_id}.txt"))
    mask = np.isin(gt["name"], classes) if keep is None else keep
    boxes = camera_to_radar_boxes(gt["location"][mask], gt["dimensions"][mask], gt["rotation_y"][mask], calib)
    sample = Det3DDataSample(metainfo=dict(sample_idx=frame_id, calib=calib, image_shape=image_shape,
                                           eval_ann_info=gt))
    sample.pred_instances_3d = InstanceData(
        bboxes_3d=torch.tensor(boxes, dtype=torch.float32),
        scores_3d=torch.linspace(0.9, 0.3, int(mask.sum())),
        labels_3d=torch.tensor([classes.index(n) for n in gt["name"][mask]], dtype=torch.int64))
    return sample


def _reference(result_dir, samples, cls, flags, min_overlap, metric, ap):
    gts = [s.metainfo["eval_ann_info"] for s in samples]
    dts = [read_label(str(result_dir / f"{s.metainfo['sample_idx']}.txt")) for s in samples]
    return ap(precisions(iou_tables(gts, dts, metric), gts, dts, cls, flags, min_overlap))


def test_vod_metric_through_the_evaluator(vod_example, tmp_path):
    root = vod_example / "radar" / "training"
    classes = ["Car", "Pedestrian", "Cyclist"]
    samples = [_sample(root, f, classes, (1216, 1936)) for f in ("00549", "01047", "01201")]
    evaluator = Evaluator(METRICS.build(dict(type="VoDMetric", result_dir=str(tmp_path / "res"))))
    evaluator.dataset_meta = dict(classes=classes)
    evaluator.process(samples[:2])
    evaluator.process(samples[2:])
    out = evaluator.evaluate(3)
    assert "vod/entire_area/mAP_3d" in out and "vod/roi/Pedestrian_bev" in out
    assert all(isinstance(v, float) for v in out.values())
    assert len(out) == 16
    # independent check: the written result files scored by the brute-force reference
    for region in ("entire_area", "roi"):
        flags = functools.partial(vod_flags, roi=region == "roi")
        for cls, m in (("Pedestrian", 0.25), ("Cyclist", 0.25)):
            expect = _reference(tmp_path / "res", samples, cls, flags, m, "3d", ap_r11)
            assert out[f"vod/{region}/{cls}_3d"] == pytest.approx(expect, abs=1e-6)
    assert out["vod/entire_area/Pedestrian_3d"] > 0


def test_frame_without_predictions_still_counts_its_ground_truth(tj4d_sample):
    # with more than 41 objects a missed one lowers the AP (up to 41, every TP is its own sample)
    root = tj4d_sample / "training"
    classes = ["Car", "Pedestrian", "Cyclist", "Truck"]
    ids = sorted(p.stem for p in (root / "label_2").glob("*.txt"))
    detected = [_sample(root, f, classes, (960, 1280)) for f in ids[:30]]
    silent = [_sample(root, f, classes, (960, 1280), keep=np.zeros(len(read_label(
        str(root / "label_2" / f"{f}.txt"))["name"]), dtype=bool)) for f in ids[30:]]
    metric = TJ4DMetric()
    metric.dataset_meta = dict(classes=classes)
    metric.process(None, [s.to_dict() for s in detected + silent])  # the Evaluator passes dicts
    both = metric.compute_metrics(metric.results)
    alone = TJ4DMetric()
    alone.dataset_meta = dict(classes=classes)
    alone.process(None, detected)
    only_detected = alone.compute_metrics(alone.results)
    assert all(len(r["dt"]["name"]) == 0 for r in metric.results[30:])
    assert sum((s.metainfo["eval_ann_info"]["name"] == "Car").sum() for s in silent) > 10
    assert both["Car_3d_hard_strict"] < only_detected["Car_3d_hard_strict"]
    gts = [r["gt"] for r in metric.results]
    dts = [r["dt"] for r in metric.results]
    assert both["Car_3d_hard_strict"] == pytest.approx(kitti_eval(gts, dts, classes, "tj4d")["Car_3d_hard_strict"])


def test_tj4d_metric_on_the_tj4d_sequence(tj4d_sample, tmp_path):
    root = tj4d_sample / "training"
    classes = ["Car", "Pedestrian", "Cyclist", "Truck"]
    ids = sorted(p.stem for p in (root / "label_2").glob("*.txt"))
    samples = [_sample(root, f, classes, (960, 1280)) for f in ids]
    metric = TJ4DMetric(result_dir=str(tmp_path / "res"))
    metric.dataset_meta = dict(classes=classes)
    evaluator = Evaluator(metric)
    evaluator.dataset_meta = dict(classes=classes)
    evaluator.process(samples)
    out = evaluator.evaluate(len(samples))
    assert "tj4d/mAP_3d_moderate" in out and "tj4d/Car_bev_hard_loose" in out
    for level in range(3):
        flags = functools.partial(tj4d_flags, level=level)
        name = ("easy", "moderate", "hard")[level]
        expect = _reference(tmp_path / "res", samples, "Car", flags, 0.5, "3d", ap_sum41)
        assert out[f"tj4d/Car_3d_{name}_strict"] == pytest.approx(expect, abs=1e-6)
    assert out["tj4d/Car_3d_easy_strict"] > 50  # the labels themselves, converted there and back


def test_metric_errors_name_the_problem(vod_example):
    root = vod_example / "radar" / "training"
    sample = _sample(root, "00549", ["Car", "Pedestrian", "Cyclist"], (1216, 1936))
    metric = VoDMetric()
    with pytest.raises(RuntimeError, match=r"dataset_meta\['classes'\]"):
        metric.process(None, [sample])
    metric.dataset_meta = dict(classes=["Car", "Pedestrian", "Cyclist"])
    no_gt = sample.clone()
    no_gt.set_metainfo(dict(eval_ann_info=None))
    del no_gt.eval_ann_info
    with pytest.raises(ValueError, match=r"data sample '00549'.*test_mode=True.*eval_ann_info"):
        metric.process(None, [no_gt])
    with pytest.raises(ValueError, match="pcd_limit_range must have 6 values"):
        VoDMetric(pcd_limit_range=[0, 1, 2])
    assert METRICS.build(dict(type="TJ4DMetric")).prefix == "tj4d"


def test_the_metrics_default_ranges_are_class_constants_that_the_kitti_files_use():
    """ref §19 / §24, typed in: the authors' post_center_range per dataset; apis reads the class constant."""
    from mmengine.config import Config

    from rgd3d_plugin.apis.results import kitti_limit_range

    vod, tj4d = [-5.0, -30.6, -6.0, 56.2, 30.6, 5.0], [-5.0, -45.0, -7.0, 75.0, 45.0, 5.0]
    assert VoDMetric().pcd_limit_range == list(VoDMetric.DEFAULT_PCD_LIMIT_RANGE) == vod
    assert TJ4DMetric().pcd_limit_range == list(TJ4DMetric.DEFAULT_PCD_LIMIT_RANGE) == tj4d
    assert VoDMetric.WRITES_KITTI_RESULT_FILES and TJ4DMetric.WRITES_KITTI_RESULT_FILES
    pcr = [0, -25.6, -3, 51.2, 25.6, 2]
    assert kitti_limit_range(Config(dict(test_evaluator=dict(type="TJ4DMetric"), point_cloud_range=pcr))) == tj4d
    explicit = dict(type="VoDMetric", pcd_limit_range=[0, -1, -1, 1, 1, 1])
    assert kitti_limit_range(Config(dict(test_evaluator=explicit, point_cloud_range=pcr))) == [0, -1, -1, 1, 1, 1]
    assert kitti_limit_range(Config(dict(test_evaluator=dict(type="Nope"), point_cloud_range=pcr))) == pcr
