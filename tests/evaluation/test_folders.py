"""Result folders: round trip, frame selection, errors that name the file, interrupted reruns, the CLI."""
import json
import os
import pathlib

import numpy as np
import pytest

from rgd3d_plugin.datasets.kitti_io import write_kitti_result
from rgd3d_plugin.evaluation import evaluate_kitti_folders, kitti_eval
from rgd3d_plugin.testing.scripts import load_script
from rgd3d_plugin.testing.synthetic_annos import make_synthetic_annos
from tests import REPO_ROOT


def _load_tool():
    return load_script(REPO_ROOT / "tools" / "eval_kitti.py")


@pytest.fixture()
def folders(tmp_path):
    gt, dt = make_synthetic_annos(12, seed=3)
    gt_dir, dt_dir = tmp_path / "label_2", tmp_path / "results"
    gt_dir.mkdir()
    dt_dir.mkdir()
    for i, (g, d) in enumerate(zip(gt, dt)):
        write_kitti_result(str(gt_dir / f"{i:05d}.txt"), g)
        write_kitti_result(str(dt_dir / f"{i:05d}.txt"), d)
    return gt, dt, gt_dir, dt_dir


def test_files_round_trip_exactly(folders):
    gt, dt, gt_dir, dt_dir = folders
    for protocol in ("vod", "tj4d", "kitti"):
        assert evaluate_kitti_folders(str(gt_dir), str(dt_dir), protocol) == kitti_eval(gt, dt, protocol=protocol)
    line = (dt_dir / "00000.txt").read_text().splitlines()[0].split()
    assert len(line) == 16
    # KITTI files hold h, w, l; the dicts hold l, h, w
    np.testing.assert_array_equal([float(v) for v in line[8:11]], dt[0]["dimensions"][0, [1, 2, 0]])


def test_frames_default_to_the_result_files(folders):
    gt, dt, gt_dir, dt_dir = folders
    os.remove(dt_dir / "00011.txt")
    (dt_dir / "00003.txt.tmp123").write_text("half a line")  # an interrupted write is not a frame
    expect = kitti_eval(gt[:11], dt[:11], protocol="vod")
    assert evaluate_kitti_folders(str(gt_dir), str(dt_dir), "vod") == expect
    ids = [f"{i:05d}" for i in range(4)]
    assert evaluate_kitti_folders(str(gt_dir), str(dt_dir), "vod", frame_ids=ids) == \
        kitti_eval(gt[:4], dt[:4], protocol="vod")


def test_missing_and_malformed_files_are_named(folders):
    _, _, gt_dir, dt_dir = folders
    (gt_dir / "00042.txt").write_text((gt_dir / "00000.txt").read_text())
    with pytest.raises(FileNotFoundError, match=r"result file missing: .*00042\.txt"):
        evaluate_kitti_folders(str(gt_dir), str(dt_dir), "vod", frame_ids=["00000", "00042"])
    os.remove(gt_dir / "00005.txt")
    with pytest.raises(FileNotFoundError, match=r"ground-truth label file missing: .*00005\.txt"):
        evaluate_kitti_folders(str(gt_dir), str(dt_dir), "vod")
    with pytest.raises(FileNotFoundError, match="result folder not found"):
        evaluate_kitti_folders(str(gt_dir), str(dt_dir / "nope"), "vod")
    lines = (dt_dir / "00002.txt").read_text().splitlines()
    lines[1] = " ".join(lines[1].split()[:12])
    (dt_dir / "00002.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"00002\.txt:2: .*15 or 16 fields.*got 12"):
        evaluate_kitti_folders(str(gt_dir), str(dt_dir), "vod", frame_ids=["00002"])
    lines[1] = lines[0].replace(lines[0].split()[5], "abc", 1)
    (dt_dir / "00002.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"00002\.txt:2: field 'bbox_y1' is not a number: 'abc'"):
        evaluate_kitti_folders(str(gt_dir), str(dt_dir), "vod", frame_ids=["00002"])
    empty = dt_dir.parent / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="no frames to evaluate"):
        evaluate_kitti_folders(str(gt_dir), str(empty), "vod")
    with pytest.raises(ValueError, match="protocol must be one of"):
        evaluate_kitti_folders(str(gt_dir), str(dt_dir), "nuscenes")


def test_interrupted_writing_then_rerun_gives_the_same_folder_and_result(folders, tmp_path, monkeypatch):
    gt, dt, gt_dir, dt_dir = folders
    clean = {p.name: p.read_text() for p in dt_dir.iterdir()}
    out = tmp_path / "rerun"
    out.mkdir()
    real_replace, calls = os.replace, []

    def dying_replace(src, dst):
        calls.append(dst)
        if len(calls) == 5:
            raise KeyboardInterrupt  # killed while renaming the 5th file
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", dying_replace)
    with pytest.raises(KeyboardInterrupt):
        for i, d in enumerate(dt):
            write_kitti_result(str(out / f"{i:05d}.txt"), d)
    monkeypatch.setattr(os, "replace", real_replace)
    assert len(list(out.glob("*.txt"))) == 4  # only whole files carry the .txt name
    for i, d in enumerate(dt):
        write_kitti_result(str(out / f"{i:05d}.txt"), d)
    assert {p.name: p.read_text() for p in out.glob("*.txt")} == clean
    assert evaluate_kitti_folders(str(gt_dir), str(out), "tj4d") == kitti_eval(gt, dt, protocol="tj4d")


def test_cli_prints_a_table_and_writes_json(folders, tmp_path, capsys, monkeypatch):
    gt, dt, gt_dir, dt_dir = folders
    tool = _load_tool()
    out = tmp_path / "ap.json"
    result = tool.main(["--protocol", "vod", str(gt_dir), str(dt_dir), "--json", str(out), "--vod-devkit-1-0-3"])
    assert result == kitti_eval(gt, dt, protocol="vod", vod_devkit_1_0_3=True)
    assert json.loads(out.read_text()) == result
    printed = capsys.readouterr().out.splitlines()
    assert "vod/entire_area" in printed and "vod/roi" in printed  # the one table formatter's layout
    roi = printed[printed.index("vod/roi"):]
    car = next(line for line in roi if line.split()[0] == "Car")
    assert car.split()[1:] == [f"{result['roi']['Car_3d']:.2f}", f"{result['roi']['Car_bev']:.2f}"]
    ids = tmp_path / "val.txt"
    ids.write_text("00000\n00001\n")
    flat = tool.main(["--protocol", "tj4d", str(gt_dir), str(dt_dir), "--frame-ids", str(ids)])
    assert flat == kitti_eval(gt[:2], dt[:2], protocol="tj4d")
    # interrupted while making the JSON: the previous file stays whole, a rerun writes the same (an interrupt
    # in the middle of the write itself: tests/runtime/test_atomic_write.py)
    monkeypatch.setattr(json, "dumps", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt))
    with pytest.raises(KeyboardInterrupt):
        tool.main([str(gt_dir), str(dt_dir), "--json", str(out)])
    assert json.loads(out.read_text()) == result
    monkeypatch.undo()
    with pytest.raises(SystemExit):
        tool.main(["--protocol", "tj4d", str(gt_dir), str(dt_dir), "--vod-devkit-1-0-3"])


def _valid_objects(label_dir, cls):
    """Objects of `cls` taller than 40 px in the raw label files (VoD's counting rule)."""
    n = 0
    for path in sorted(pathlib.Path(label_dir).glob("*.txt")):
        for line in path.read_text().splitlines():
            f = line.split()
            n += f[0] == cls and float(f[7]) - float(f[5]) > 40 and int(f[2]) <= 4
    return n


def test_real_vod_labels_scored_against_themselves(vod_example, tmp_path):
    label_dir = vod_example / "radar" / "training" / "label_2"
    results = tmp_path / "results"
    results.mkdir()
    for path in label_dir.glob("*.txt"):
        # the labels as detections: the 16th field (1 in VoD's files) is the score
        lines = [" ".join(line.split()[:15] + ["1.0"]) for line in path.read_text().splitlines()]
        (results / path.name).write_text("\n".join(lines) + "\n")
    ap = evaluate_kitti_folders(str(label_dir), str(results), "vod")["entire_area"]
    for cls in ("Pedestrian", "Cyclist"):
        n = _valid_objects(label_dir, cls)
        assert n > 0
        # n TPs over n objects: the first n of 41 samples are 1 (n < 41 here)
        assert ap[f"{cls}_3d"] == pytest.approx(len(range(0, n, 4)) / 11 * 100)
