"""kitti_eval against the brute-force loops of reference.py on random frames."""
import functools

import numpy as np
import pytest

from rgd3d_plugin.evaluation import kitti_eval
from rgd3d_plugin.testing.synthetic_annos import make_synthetic_annos
from tests.evaluation.reference import (
    ap_r11,
    ap_r40,
    ap_sum41,
    iou_tables,
    kitti_flags,
    precisions,
    tj4d_flags,
    vod_flags,
)


def _dense_frames(seed, frames=6):
    gt, dt = make_synthetic_annos(frames, objects_per_frame=14, fp_per_frame=4, seed=seed)
    rng = np.random.default_rng(seed)
    for g, d in zip(gt, dt):
        # spread the ranges over TJ4D's three levels and duplicate some detections (ties in matching)
        g["location"][:, 2] = np.where(g["location"][:, 2] > 0, g["location"][:, 2] * 1.6, g["location"][:, 2])
        d["location"][:, 2] *= 1.6
        dup = np.flatnonzero(rng.random(len(d["name"])) < 0.2)
        for k in d:
            d[k] = np.concatenate([d[k], d[k][dup]])
        d["score"][len(d["score"]) - len(dup):] = rng.random(len(dup))
    return gt, dt


@pytest.fixture(scope="module")
def frames():
    gt, dt = _dense_frames(seed=7)
    tables = {m: iou_tables(gt, dt, m) for m in ("3d", "bev")}
    return gt, dt, tables


def test_tj4d_matches_bruteforce(frames):
    gt, dt, tables = frames
    ours = kitti_eval(gt, dt, protocol="tj4d")
    checked = 0
    for cls in ("Car", "Pedestrian", "Cyclist"):  # the synthetic frames hold no Truck
        for level_idx, level in enumerate(("easy", "moderate", "hard")):
            flags = functools.partial(tj4d_flags, level=level_idx)
            for metric in ("3d", "bev"):
                for tag, m in (("strict", 0.5), ("loose", 0.25)):
                    prec = precisions(tables[metric], gt, dt, cls, flags, m)
                    assert not np.isnan(prec).any()
                    assert ours[f"{cls}_{metric}_{level}_{tag}"] == pytest.approx(ap_sum41(prec), abs=1e-9)
                    checked += ours[f"{cls}_{metric}_{level}_{tag}"] > 0
    assert checked >= 20  # most values are non-trivial
    assert ours["Truck_3d_hard_strict"] == 0.0
    for level in ("easy", "moderate", "hard"):
        expect = np.mean([ours[f"Car_3d_{level}_strict"], ours[f"Pedestrian_3d_{level}_loose"],
                          ours[f"Cyclist_3d_{level}_loose"], ours[f"Truck_3d_{level}_strict"]])
        assert ours[f"mAP_3d_{level}"] == pytest.approx(expect, abs=1e-12)


def test_vod_matches_bruteforce(frames):
    gt, dt, tables = frames
    ours = kitti_eval(gt, dt, protocol="vod")
    for region in ("entire_area", "roi"):
        flags = functools.partial(vod_flags, roi=region == "roi")
        for cls, m in (("Car", 0.5), ("Pedestrian", 0.25), ("Cyclist", 0.25)):
            for metric in ("3d", "bev"):
                prec = precisions(tables[metric], gt, dt, cls, flags, m)
                assert ours[region][f"{cls}_{metric}"] == pytest.approx(ap_r11(prec), abs=1e-9)


def test_kitti_matches_bruteforce():
    # tight detections (KITTI asks 0.7 for cars) of near objects, truncation spread over the levels
    gt, _ = make_synthetic_annos(6, objects_per_frame=14, seed=8)
    rng = np.random.default_rng(8)
    dt = []
    for g in gt:
        g["truncated"] = rng.choice([0.0, 0.2, 0.4, 0.6], len(g["name"]))
        g["location"][:, 2] = np.where(g["location"][:, 2] > 0, g["location"][:, 2] * 0.5, g["location"][:, 2])
        keep = np.flatnonzero(np.isin(g["name"], ["Car", "Pedestrian", "Cyclist"])
                              & (rng.random(len(g["name"])) < 0.85))
        d = {k: np.asarray(v)[keep].copy() for k, v in g.items()}
        d["location"] += rng.normal(0, 0.05, d["location"].shape)
        d["bbox"][:, 3] += rng.normal(0, 5, len(keep))
        d["score"] = rng.random(len(keep))
        dt.append(d)
    tables = {m: iou_tables(gt, dt, m) for m in ("3d", "bev")}
    ours = kitti_eval(gt, dt, protocol="kitti")
    assert sum(v > 0 for v in ours.values()) >= 12
    for level_idx, level in enumerate(("easy", "moderate", "hard")):
        flags = functools.partial(kitti_flags, level=level_idx)
        for cls, m in (("Car", 0.7), ("Pedestrian", 0.5), ("Cyclist", 0.5)):
            for metric in ("3d", "bev"):
                prec = precisions(tables[metric], gt, dt, cls, flags, m)
                assert ours[f"{cls}_{metric}_{level}"] == pytest.approx(ap_r40(prec), abs=1e-9)


def test_vod_1_0_3_rotation_offset_matches_bruteforce(frames):
    gt, dt, _ = frames
    ours = kitti_eval(gt, dt, protocol="vod", vod_devkit_1_0_3=True)["entire_area"]
    tables = iou_tables(gt, dt, "3d", dt_rotation_offset=0.01)
    flags = functools.partial(vod_flags, roi=False)
    assert ours["Car_3d"] == pytest.approx(ap_r11(precisions(tables, gt, dt, "Car", flags, 0.5)), abs=1e-9)
