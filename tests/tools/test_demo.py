"""The quick demo end to end, then tools/test.py, tools/benchmark.py and tools/visualize.py on its checkpoint.

The demo runs once per session (tests/conftest.py's `demo_dir`); set RGD3D_DEMO_DIR to the work dir of a
finished `python tools/demo.py --quick` run (CI does) to reuse it instead.
"""
import json
import os
import subprocess
import sys

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from rgd3d_plugin.visualization import GT_COLOR
from tests import REPO_ROOT

CONFIG = REPO_ROOT / "configs" / "demo" / "rgd3d_demo.py"
PILLAR = REPO_ROOT / "configs" / "demo" / "pillar_demo.py"
REAL_FRAMES = ("00549", "01047", "01201")


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))


def _tool(name, *args, timeout=300):
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / name), *map(str, args)], env=_env(),
                          capture_output=True, text=True, timeout=timeout, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout


def green_pixels(png):
    rgb = mpimg.imread(png)[..., :3]
    return int(np.all(np.abs(rgb - np.array(to_rgb(GT_COLOR))) < 0.08, axis=-1).sum())


def _opts(demo_dir):
    data = demo_dir / "data" / "synthetic_vod"
    return ["--cfg-options", f"test_dataloader.dataset.data_root={data}"]


def _checkpoint(demo_dir):
    return (demo_dir / "train" / "last_checkpoint").read_text().strip()


@pytest.mark.slow
def test_demo_writes_the_evaluator_dict_and_kitti_files(demo_dir):
    metrics = json.loads((demo_dir / "metrics.json").read_text())
    for region in ("entire_area", "roi"):
        for cls in ("Car", "Pedestrian", "Cyclist"):
            assert 0.0 <= metrics[f"vod/{region}/{cls}_3d"] <= 100.0
    val_ids = (demo_dir / "data" / "synthetic_vod" / "radar_5_scans" / "ImageSets" / "val.txt").read_text().split()
    assert sorted(p.stem for p in (demo_dir / "kitti").glob("*.txt")) == sorted(val_ids)


@pytest.mark.slow
def test_demo_pictures_show_the_ground_truth(vod_example, demo_dir):
    """The demo draws the real VoD frames; `vod_example` comes first, so without them it skips before any demo."""
    pictures = demo_dir / "pictures"
    for frame in REAL_FRAMES:  # every real frame has labelled objects: green boxes must be drawn
        assert green_pixels(pictures / f"{frame}_bev.png") > 30, frame
        assert green_pixels(pictures / f"{frame}_camera.png") > 300, frame
        assert (pictures / f"{frame}_features.png").is_file()


@pytest.mark.slow
def test_test_script_on_the_demo_checkpoint(demo_dir, tmp_path):
    out = _tool("test.py", CONFIG, _checkpoint(demo_dir), "--work-dir", tmp_path / "w", "--out", tmp_path / "out",
                "--show-dir", tmp_path / "show", *_opts(demo_dir))
    assert "vod/entire_area" in out and "vod/roi" in out  # the printed tables
    again = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert again == pytest.approx(json.loads((demo_dir / "metrics.json").read_text()))  # same checkpoint, same AP
    pngs = sorted((tmp_path / "show").glob("*_bev.png"))
    assert len(pngs) == len(list((tmp_path / "out" / "kitti").glob("*.txt"))) > 0
    assert sum(green_pixels(p) > 30 for p in pngs) >= len(pngs) // 2  # most synthetic frames hold objects


@pytest.mark.slow
def test_benchmark_on_the_demo_checkpoint(demo_dir):
    out = _tool("benchmark.py", CONFIG, _checkpoint(demo_dir), "--samples", 6, "--warmup", 2, "--stage-samples", 3,
                "--compare", PILLAR, "--json", *_opts(demo_dir))
    result = json.loads(out.strip().splitlines()[-1])
    assert result["samples"] == 6 and result["fps"] > 0 and result["compare"]["fps"] > 0
    assert result["fps_ratio"] == pytest.approx(result["fps"] / result["compare"]["fps"])
    assert result["fps"] == pytest.approx(1e3 / result["ms_per_frame"])
    stages = result["stages_ms"]
    assert all(stages[s] > 0 for s in ("encoder", "splat", "backbone + neck", "head", "decoding + NMS"))
    assert result["compare"]["stages_ms"]["preprocess"] > 0  # the pillar model voxelises there


@pytest.mark.slow
def test_visualize_selected_frames_and_errors(demo_dir, tmp_path):
    val = (demo_dir / "data" / "synthetic_vod" / "radar_5_scans" / "ImageSets" / "val.txt").read_text().split()
    out = _tool("visualize.py", CONFIG, _checkpoint(demo_dir), "--out-dir", tmp_path, "--frames", val[0],
                *_opts(demo_dir))
    assert out.split() == [str(tmp_path / f"{val[0]}_bev.png")]
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "visualize.py"), str(CONFIG),
                           _checkpoint(demo_dir), "--out-dir", str(tmp_path), "--frames", "nope", *_opts(demo_dir)],
                          env=_env(), capture_output=True, text=True, cwd=REPO_ROOT)
    assert proc.returncode != 0 and "--frames: ['nope'] are not in the test set" in proc.stderr


def _recording_config(tmp_path):
    """The demo config plus the loss / parameter recorder of tests/toy/components.py."""
    path = tmp_path / "recorded_demo.py"
    path.write_text(f"_base_ = [{str(CONFIG)!r}]\n"
                    "custom_imports = dict(imports=['rgd3d_plugin.engine', 'tests.toy.components'], "
                    "allow_failed_imports=False)\n"
                    "custom_hooks = [dict(type='ToolsLossRecorderHook'), dict(type='EpochSeedHook'), "
                    "dict(type='AdaptiveThreadsHook')]\n")
    return path


def _small_run_opts(demo_dir, epochs):
    data = demo_dir / "data" / "synthetic_vod"
    # 8 frames at batch 4: 2 iterations per epoch.
    return ["--seed", "3", "--deterministic", "--cfg-options", f"train_dataloader.dataset.data_root={data}",
            f"test_dataloader.dataset.data_root={data}", "train_dataloader.dataset.indices=8",
            f"train_cfg.max_epochs={epochs}"]


def _rows(work_dir, rank=0):
    lines = (work_dir / f"losses_rank{rank}.jsonl").read_text().splitlines()
    return {r["iter"]: {k: v for k, v in r.items() if "loss" in k} for r in map(json.loads, lines)}


def _tool_env_with_testkit():
    return dict(_env(), PYTHONPATH=str(REPO_ROOT))


@pytest.mark.slow
def test_real_config_resume_gives_the_uninterrupted_losses(demo_dir, tmp_path):
    cfg = _recording_config(tmp_path)
    train = [sys.executable, str(REPO_ROOT / "tools" / "train.py"), str(cfg)]
    env = _tool_env_with_testkit()
    for work_dir, epochs, extra in (("full", 3, []), ("part", 1, []), ("part", 3, ["--resume"])):
        args = ["--work-dir", str(tmp_path / work_dir), *extra, *_small_run_opts(demo_dir, epochs)]
        proc = subprocess.run(train + args, env=env, capture_output=True, text=True, timeout=300, cwd=REPO_ROOT)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    full, part = _rows(tmp_path / "full"), _rows(tmp_path / "part")
    assert sorted(full) == sorted(part) == list(range(1, 7))
    assert full == part  # bit-identical loss terms (float.hex), every one of the 9 loss terms
    assert len(full[1]) >= 9


@pytest.mark.slow
def test_real_config_dist_train_two_cpu_ranks_hold_identical_parameters(demo_dir, tmp_path):
    cmd = ["bash", str(REPO_ROOT / "tools" / "dist_train.sh"), str(_recording_config(tmp_path)), "2",
           "--work-dir", str(tmp_path / "dist"), *_small_run_opts(demo_dir, 1)]
    proc = subprocess.run(cmd, env=dict(_tool_env_with_testkit(), PORT="29531"), capture_output=True, text=True,
                          timeout=300, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    import torch

    p0, p1 = (torch.load(tmp_path / "dist" / f"params_rank{r}.pt") for r in (0, 1))
    assert len(p0) > 50 and p0.keys() == p1.keys()
    assert all(torch.equal(p0[k], p1[k]) for k in p0)
    assert _rows(tmp_path / "dist", 0)[1] != _rows(tmp_path / "dist", 1)[1]  # different frames per rank
