"""kitti_eval's input checks: each error names the argument, frame and field."""
import numpy as np
import pytest

from rgd3d_plugin.evaluation import kitti_eval
from rgd3d_plugin.testing.synthetic_annos import make_synthetic_annos


@pytest.fixture()
def annos():
    return make_synthetic_annos(3, seed=9)


def test_empty_inputs_score_zero():
    assert kitti_eval([], [], protocol="tj4d")["mAP_3d_hard"] == 0.0
    empty = dict(name=np.zeros(0, dtype=str), bbox=np.zeros((0, 4)), dimensions=np.zeros((0, 3)),
                 location=np.zeros((0, 3)), rotation_y=np.zeros(0), score=np.zeros(0),
                 truncated=np.zeros(0), occluded=np.zeros(0))
    assert kitti_eval([empty], [empty], protocol="vod")["roi"]["mAP_bev"] == 0.0


def test_bad_annotations_are_named(annos):
    gt, dt = annos
    with pytest.raises(ValueError, match="one dict per frame each, got 3 and 2"):
        kitti_eval(gt, dt[:2])
    with pytest.raises(TypeError, match="gt_annos must be a list of per-frame dicts"):
        kitti_eval(gt[0], dt)
    bad = [dict(d) for d in dt]
    del bad[1]["score"]
    with pytest.raises(ValueError, match=r"dt_annos\[1\] has no 'score' field"):
        kitti_eval(gt, bad)
    bad = [dict(g) for g in gt]
    bad[2]["bbox"] = bad[2]["bbox"][:, :3]
    with pytest.raises(ValueError, match=r"gt_annos\[2\]\['bbox'\] has shape \(\d+, 3\), expected \(\d+, 4\)"):
        kitti_eval(bad, dt)
    bad = [dict(d) for d in dt]
    bad[0]["location"] = bad[0]["location"].copy()
    bad[0]["location"][0, 1] = np.nan
    with pytest.raises(ValueError, match=r"dt_annos\[0\]\['location'\] contains NaN or Inf"):
        kitti_eval(gt, bad)
    bad = [dict(d) for d in dt]
    bad[1]["dimensions"] = -bad[1]["dimensions"]
    with pytest.raises(ValueError, match=r"dt_annos\[1\]: object '\w+' has negative dimensions"):
        kitti_eval(gt, bad)
    bad = [dict(d) for d in dt]
    bad[0]["score"] = np.array(["high"] * len(bad[0]["name"]))
    with pytest.raises(ValueError, match=r"dt_annos\[0\]\['score'\] is not numeric"):
        kitti_eval(gt, bad)


def test_bad_protocol_options_and_classes(annos):
    gt, dt = annos
    with pytest.raises(ValueError, match="protocol must be one of"):
        kitti_eval(gt, dt, protocol="waymo")
    with pytest.raises(ValueError, match="protocol 'tj4d' takes no options"):
        kitti_eval(gt, dt, protocol="tj4d", vod_devkit_1_0_3=True)
    with pytest.raises(ValueError, match=r"classes \['Truck'\] are not in the 'vod' protocol"):
        kitti_eval(gt, dt, ["Car", "Truck"], "vod")
    only_car = kitti_eval(gt, dt, ["Car"], "kitti")
    assert set(only_car) == {f"{p}_{lvl}" for p in ("Car_3d", "Car_bev", "mAP_3d", "mAP_bev")
                             for lvl in ("easy", "moderate", "hard")}
    assert only_car["mAP_3d_moderate"] == only_car["Car_3d_moderate"]
