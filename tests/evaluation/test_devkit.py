"""The 'vod' protocol with vod_devkit_1_0_3=True equals the VoD devkit (vod-tudelft 1.0.3) exactly.

The devkit runs in its own environment (it needs numba and installs a top-level `tests` package):
    bash tools/setup_devkit_env.sh      # creates .devkit-venv once
Set RGD3D_VOD_DEVKIT_PYTHON to use another interpreter. The tests skip without the devkit, unless
RGD3D_REQUIRE_VOD_DEVKIT=1 (CI sets it): then they fail. All cases run in one devkit process.
"""
import math
import pathlib

import numpy as np
import pytest

from rgd3d_plugin.datasets.kitti_io import write_kitti_result
from rgd3d_plugin.evaluation import evaluate_kitti_folders
from rgd3d_plugin.testing.synthetic_annos import make_synthetic_annos
from rgd3d_plugin.testing.vod_devkit import run_vod_devkit

KEYS = [f"{c}_{m}" for c in ("Car", "Pedestrian", "Cyclist") for m in ("3d", "bev")]


def _write(root: pathlib.Path, gt, dt):
    (root / "label_2").mkdir(parents=True)
    (root / "results").mkdir()
    for i, (g, d) in enumerate(zip(gt, dt)):
        write_kitti_result(str(root / "label_2" / f"{i:05d}.txt"), g)
        write_kitti_result(str(root / "results" / f"{i:05d}.txt"), d)
    return str(root / "label_2"), str(root / "results")


def _car(location, ry, score=None):
    n = 1
    d = dict(name=np.array(["Car"]), truncated=np.zeros(n), occluded=np.zeros(n, dtype=np.int64), alpha=np.zeros(n),
             bbox=np.array([[100.0, 200.0, 200.0, 300.0]]), dimensions=np.array([[4.0, 1.5, 1.8]]),
             location=np.array([location], float), rotation_y=np.array([ry]))
    d["score"] = np.array([0.0 if score is None else score])
    return d


def _switch_case():
    """One Car per frame; its detection is shifted 1.326 m along the heading and turned by -0.01 rad:
    BEV IoU 0.502 with 1.0.3's +0.01 rad, 0.4985 without."""
    dx = 4 * (1 - 0.502) / (1 + 0.502)
    gt = [_car((0.0, 1.5, 10.0), 0.3) for _ in range(41)]
    dt = [_car((dx * math.cos(0.3), 1.5, 10.0 - dx * math.sin(0.3)), 0.29, 0.5 + 0.01 * i) for i in range(41)]
    return gt, dt


def _nan_case():
    """An ignored GT takes the only counting detection at its threshold: 0 / 0 precision (NaN)."""
    gt = _car((0.0, 1.5, 10.0), 0.0)
    gt = {k: np.concatenate([v, v]) for k, v in gt.items()}
    gt["location"][1, 0] = 0.3
    gt["bbox"][0, 3] = 230.0  # 30 px: ignored
    dt = {k: np.concatenate([v, v]) for k, v in _car((0.15, 1.5, 10.0), 0.0).items()}
    dt["bbox"][1, 3] = 220.0  # 20 px: an ignored detection
    dt["score"] = np.array([0.5, 0.9])
    return [gt], [dt]


def _small_other_class_case():
    """A small Pedestrian detection on each Car (the devkit's order of checks)."""
    gt, dt = make_synthetic_annos(15, objects_per_frame=6, fp_per_frame=1, seed=12)
    for g, d in zip(gt, dt):
        cars = np.flatnonzero(g["name"] == "Car")[:1]
        extra = {k: np.asarray(v)[cars] for k, v in g.items()}
        extra["name"] = np.array(["Pedestrian"] * len(cars))
        extra["bbox"] = extra["bbox"].copy()
        extra["bbox"][:, 3] = extra["bbox"][:, 1] + 20.0
        extra["score"] = np.full(len(cars), 0.99)
        for k in d:
            d[k] = np.concatenate([d[k], extra[k]])
    return gt, dt


@pytest.fixture(scope="module")
def cases(tmp_path_factory, vod_devkit_python):
    root = tmp_path_factory.mktemp("devkit")
    named = {f"random_{seed}": make_synthetic_annos(15, seed=seed) for seed in (0, 1)}
    named["dense_fp"] = make_synthetic_annos(8, objects_per_frame=30, fp_per_frame=20, seed=5)
    named["switch"] = _switch_case()
    named["small_other_class"] = _small_other_class_case()
    named["nan_precision"] = _nan_case()
    named["empty_results"] = (named["random_0"][0], [{k: v[:0] for k, v in d.items()} for d in named["random_0"][1]])
    dirs = {name: _write(root / name, gt, dt) for name, (gt, dt) in named.items()}
    runs = run_vod_devkit(vod_devkit_python, list(dirs.values()))
    return {name: (d, run["result"]) for (name, d), run in zip(dirs.items(), runs)}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["random_0", "random_1", "dense_fp", "switch",
                                  "small_other_class", "empty_results", "nan_precision"])
def test_equals_devkit_1_0_3(cases, name):
    (gt_dir, dt_dir), ref = cases[name]
    ours = evaluate_kitti_folders(gt_dir, dt_dir, "vod", vod_devkit_1_0_3=True)
    for region in ("entire_area", "roi"):
        for key in KEYS:
            assert ours[region][key] == pytest.approx(ref[region][f"{key}_all"], abs=1e-9, nan_ok=True), \
                (region, key)
    if name == "switch":
        assert ref["entire_area"]["Car_bev_all"] == pytest.approx(100.0)
        assert evaluate_kitti_folders(gt_dir, dt_dir, "vod")["entire_area"]["Car_bev"] == 0.0
    if name == "nan_precision":  # the devkit's 0 / 0, reproduced
        assert np.isnan(ref["entire_area"]["Car_3d_all"]) and np.isnan(ours["entire_area"]["Car_3d"])
    if name.startswith("random"):
        assert ref["entire_area"]["Car_3d_all"] > 10  # a non-trivial comparison
