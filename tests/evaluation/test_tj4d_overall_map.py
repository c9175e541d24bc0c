"""TJ4D overall mAP: the authors' rule and the official script's, from per-class APs worked out by hand.

Every class has n objects (at most 41), one per frame, far apart, each with one detection of its own
score. A detection is either the object itself (IoU 1) or the object shifted by half its length along
its heading (BEV and 3D IoU (l - l/2) / (l + l/2) = 1/3: a hit at the loose 0.25, a miss at the strict
0.5). With n <= 41 counting objects every true positive is its own sample of the 41-sum / 40 AP, so
the AP is n / 40 (in percent: 2.5 n) where the detections hit, and 0 where none does.
"""
import json

import numpy as np
import pytest

from rgd3d_plugin.datasets.kitti_io import write_kitti_result
from rgd3d_plugin.evaluation import TJ4DMetric, evaluate_kitti_folders, kitti_eval
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT

# class: (objects, detection hits at IoU 1 (True) or 1/3 (False), (l, h, w), camera x)
CASE = {"Car": (8, False, (4.0, 1.5, 1.8), -15.0), "Pedestrian": (4, False, (0.8, 1.7, 0.8), -5.0),
        "Cyclist": (12, False, (1.8, 1.6, 0.7), 5.0), "Truck": (2, True, (8.0, 3.0, 2.5), 15.0)}
STRICT = {"Car": 0.0, "Pedestrian": 0.0, "Cyclist": 0.0, "Truck": 5.0}     # 2.5 n where IoU 1 hits
LOOSE = {"Car": 20.0, "Pedestrian": 10.0, "Cyclist": 30.0, "Truck": 5.0}   # 2.5 n: both kinds hit
AUTHORS = (STRICT["Car"] + LOOSE["Pedestrian"] + LOOSE["Cyclist"] + STRICT["Truck"]) / 4    # 11.25
OFFICIAL = (LOOSE["Car"] + LOOSE["Pedestrian"] + STRICT["Cyclist"] + STRICT["Truck"]) / 4   # 8.75


def _frames():
    gts, dts = [], []
    for f in range(max(n for n, *_ in CASE.values())):
        present = [c for c, (n, *_) in CASE.items() if f < n]
        k = len(present)
        dims = np.array([CASE[c][2] for c in present]).reshape(k, 3)
        loc = np.array([[CASE[c][3], 1.5, 20.0] for c in present]).reshape(k, 3)
        shift = np.array([0.0 if CASE[c][1] else CASE[c][2][0] / 2 for c in present])
        common = dict(name=np.array(present, dtype=str), truncated=np.zeros(k), occluded=np.zeros(k, np.int64),
                      alpha=np.zeros(k), bbox=np.tile([100.0, 200.0, 200.0, 300.0], (k, 1)), dimensions=dims,
                      rotation_y=np.zeros(k))  # ry = 0: the heading is camera +x
        gts.append(dict(common, location=loc, score=np.zeros(k)))
        dts.append(dict(common, location=loc + shift[:, None] * [1.0, 0.0, 0.0], score=0.5 + 0.01 * f + np.zeros(k)))
    return gts, dts


def _check_overall(result, expect):
    for metric in ("3d", "bev"):
        for level in ("easy", "moderate", "hard"):
            assert result[f"mAP_{metric}_{level}"] == pytest.approx(expect, abs=1e-9)


def test_per_class_aps_are_the_hand_computed_ones():
    result = kitti_eval(*_frames(), protocol="tj4d")
    for cls in CASE:
        for metric in ("3d", "bev"):
            for level in ("easy", "moderate", "hard"):  # every object is 20 m away
                assert result[f"{cls}_{metric}_{level}_strict"] == pytest.approx(STRICT[cls], abs=1e-9)
                assert result[f"{cls}_{metric}_{level}_loose"] == pytest.approx(LOOSE[cls], abs=1e-9)


def test_the_two_rules_give_their_hand_computed_overall_maps():
    gt, dt = _frames()
    assert AUTHORS == 11.25 and OFFICIAL == 8.75
    _check_overall(kitti_eval(gt, dt, protocol="tj4d"), AUTHORS)  # the default
    _check_overall(kitti_eval(gt, dt, protocol="tj4d", tj4d_overall_map="authors"), AUTHORS)
    official = kitti_eval(gt, dt, protocol="tj4d", tj4d_overall_map="official")
    _check_overall(official, OFFICIAL)
    # only the overall mAP depends on the rule
    authors = kitti_eval(gt, dt, protocol="tj4d")
    assert {k: v for k, v in official.items() if not k.startswith("mAP")} == \
        {k: v for k, v in authors.items() if not k.startswith("mAP")}


def test_a_class_subset_averages_its_own_columns():
    gt, dt = _frames()
    result = kitti_eval(gt, dt, classes=["Cyclist", "Car"], protocol="tj4d", tj4d_overall_map="official")
    _check_overall(result, (STRICT["Cyclist"] + LOOSE["Car"]) / 2)


@pytest.fixture()
def folders(tmp_path):
    gt, dt = _frames()
    for sub, frames in (("label_2", gt), ("results", dt)):
        (tmp_path / sub).mkdir()
        for i, frame in enumerate(frames):
            write_kitti_result(str(tmp_path / sub / f"{i:06d}.txt"), frame)
    return str(tmp_path / "label_2"), str(tmp_path / "results")


def test_folder_api_passes_the_rule_through(folders):
    _check_overall(evaluate_kitti_folders(*folders, "tj4d"), AUTHORS)
    _check_overall(evaluate_kitti_folders(*folders, "tj4d", tj4d_overall_map="official"), OFFICIAL)


def test_cli_option_passes_the_rule_through(folders, tmp_path, capsys):
    tool = load_script(REPO_ROOT / "tools" / "eval_kitti.py")
    out = tmp_path / "ap.json"
    tool.main(["--protocol", "tj4d", *folders, "--tj4d-overall-map", "official", "--json", str(out)])
    _check_overall(json.loads(out.read_text()), OFFICIAL)
    assert tool.main(["--protocol", "tj4d", *folders])["mAP_3d_moderate"] == pytest.approx(AUTHORS)
    capsys.readouterr()
    with pytest.raises(SystemExit):
        tool.main(["--protocol", "vod", *folders, "--tj4d-overall-map", "official"])
    assert "--tj4d-overall-map applies to --protocol tj4d only" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        tool.main(["--protocol", "tj4d", *folders, "--tj4d-overall-map", "paper"])
    assert "invalid choice: 'paper'" in capsys.readouterr().err


def test_metric_passes_the_rule_through():
    gt, dt = _frames()
    results = [dict(sample_idx=f"{i:06d}", gt=g, dt=d) for i, (g, d) in enumerate(zip(gt, dt))]
    for rule, expect in ((None, AUTHORS), ("authors", AUTHORS), ("official", OFFICIAL)):
        metric = TJ4DMetric() if rule is None else TJ4DMetric(tj4d_overall_map=rule)
        metric.dataset_meta = dict(classes=list(CASE))
        out = metric.compute_metrics(results)
        assert out["mAP_3d_moderate"] == pytest.approx(expect, abs=1e-9)
        assert out["Cyclist_3d_moderate_loose"] == pytest.approx(LOOSE["Cyclist"], abs=1e-9)


def test_bad_rule_values_and_other_protocols_are_refused_by_name(folders):
    gt, dt = _frames()
    with pytest.raises(ValueError, match=r"tj4d_overall_map must be one of \['authors', 'official'\], got 'paper'"):
        kitti_eval(gt, dt, protocol="tj4d", tj4d_overall_map="paper")
    with pytest.raises(ValueError, match=r"tj4d_overall_map must be one of .*, got None"):
        kitti_eval(gt, dt, protocol="tj4d", tj4d_overall_map=None)
    with pytest.raises(ValueError, match=r"tj4d_overall_map must be one of .*, got \['official'\]"):
        kitti_eval(gt, dt, protocol="tj4d", tj4d_overall_map=["official"])
    for protocol, takes in (("vod", "it takes vod_devkit_1_0_3"), ("kitti", "it takes none")):
        with pytest.raises(ValueError, match=rf"protocol '{protocol}' takes no options \['tj4d_overall_map'\] "
                                             rf"\({takes}\)"):
            kitti_eval(gt, dt, protocol=protocol, tj4d_overall_map="official")
    # the folder API refuses before reading a file, the metric when it is built
    with pytest.raises(ValueError, match="tj4d_overall_map must be one of"):
        evaluate_kitti_folders("no/such/labels", "no/such/results", "tj4d", tj4d_overall_map="Official")
    with pytest.raises(ValueError, match="protocol 'vod' takes no options"):
        evaluate_kitti_folders(*folders, "vod", tj4d_overall_map="official")
    with pytest.raises(ValueError, match=r"tj4d_overall_map must be one of .*, got 'strict'"):
        TJ4DMetric(tj4d_overall_map="strict")
