"""mmdet3d's own Runner with PGE + GaussianSplatScatter in its shipped PointPillars config, on real TJ4D frames:
train 2 iterations, validate with its KittiMetric, write a checkpoint, then `load_from` that checkpoint in a
fresh process whose config imports only `rgd3d_plugin` (torch's weights_only=True loading, which must accept
mmengine's checkpoint and refuse a pickle that carries code)."""
import copy
import json
import os
import pathlib
import pickle
import subprocess
import sys
import textwrap

import pytest
import torch

from tests.interop.interop_configs import POINTPILLARS, load_config, pointpillars_on_tj4d, with_gaussian_pair
from tests.interop.interop_frames import (
    TJ4D_IMAGE_SHAPE,
    TJ4D_POINT_DIMS,
    TJ4D_RANGE,
    tj4d_frame_paths,
    write_kitti_infos,
)

pytestmark = pytest.mark.slow
FRAMES = 4
KITTI_CLASSES = ["Pedestrian", "Cyclist", "Car"]


def radar_pipeline(pipeline: list) -> list:
    """The shipped pipeline on TJ4D points: 8 features, the TJ4D range, no ground-truth database sampling
    (mmdet3d's ObjectSample needs a database built by its create_data tool from a whole dataset)."""
    out = []
    for step in copy.deepcopy(pipeline):
        if step["type"] == "ObjectSample":
            continue
        if step["type"] == "LoadPointsFromFile":
            step.update(load_dim=TJ4D_POINT_DIMS, use_dim=TJ4D_POINT_DIMS)
        if "point_cloud_range" in step:
            step["point_cloud_range"] = TJ4D_RANGE
        if "transforms" in step:
            step["transforms"] = radar_pipeline(step["transforms"])
        out.append(step)
    return out


def runner_config(tmp: pathlib.Path, tj4d_sample: pathlib.Path):
    """The shipped PointPillars car config with the Gaussian pair, on TJ4D frames, 2 iterations, CPU sized."""
    cfg = load_config(POINTPILLARS, tmp,
                      "custom_imports = dict(imports=['rgd3d_plugin'], allow_failed_imports=False)\n")
    # Labels in the index space of KittiDataset's classes, which its `metainfo=dict(classes=['Car'])` maps.
    infos = write_kitti_infos(tj4d_frame_paths(tj4d_sample)[:FRAMES], TJ4D_POINT_DIMS, KITTI_CLASSES,
                              TJ4D_IMAGE_SHAPE, tmp / "tj4d_infos.pkl")
    cfg.model = with_gaussian_pair(pointpillars_on_tj4d(cfg), "voxel_encoder", "middle_encoder")
    # Every box is kept (not only scores > 0.1): a 2-iteration model then still predicts, so that comparing
    # predictions before and after the reload compares real boxes.
    cfg.model.test_cfg.score_thr = 0.0
    dataset = dict(type="KittiDataset", data_root=str(tj4d_sample / "training"), ann_file=str(infos),
                   data_prefix=dict(pts="velodyne"), metainfo=dict(classes=["Car"]),
                   modality=dict(use_lidar=True, use_camera=False), box_type_3d="LiDAR")
    train_pipeline = radar_pipeline(cfg.train_dataloader.dataset.dataset.pipeline)
    test_pipeline = radar_pipeline(cfg.test_dataloader.dataset.pipeline)
    loader = dict(num_workers=0, persistent_workers=False, drop_last=False)
    cfg.train_dataloader = dict(loader, batch_size=2, sampler=dict(type="DefaultSampler", shuffle=True),
                                dataset=dict(dataset, pipeline=train_pipeline, test_mode=False))
    cfg.val_dataloader = dict(loader, batch_size=1, sampler=dict(type="DefaultSampler", shuffle=False),
                              dataset=dict(dataset, pipeline=test_pipeline, test_mode=True))
    cfg.test_dataloader = cfg.val_dataloader
    predictions = str(tmp / "predictions.pkl")
    cfg.val_evaluator = [dict(type="KittiMetric", ann_file=str(infos), metric="bbox"),
                         dict(type="DumpResults", out_file_path=predictions)]
    cfg.test_evaluator = cfg.val_evaluator
    cfg.train_cfg = dict(type="IterBasedTrainLoop", max_iters=2, val_interval=2)
    cfg.param_scheduler = [dict(type="ConstantLR", factor=1.0, begin=0, end=2, by_epoch=False)]
    cfg.default_hooks.checkpoint = dict(type="CheckpointHook", interval=2, by_epoch=False)
    cfg.default_hooks.logger = dict(type="LoggerHook", interval=1)
    cfg.log_processor = dict(type="LogProcessor", window_size=1, by_epoch=False)
    cfg.randomness = dict(seed=0)
    cfg.work_dir = str(tmp / "work")
    return cfg, predictions


# Run in a fresh interpreter: nothing of this test process (no rgd3d_plugin.engine import) can help the load.
FRESH_RUNNER = textwrap.dedent("""
    import json, sys
    from mmengine.config import Config
    from mmengine.runner import Runner
    cfg = Config.fromfile(sys.argv[1])
    assert cfg.custom_imports == dict(imports=['rgd3d_plugin'], allow_failed_imports=False)
    assert 'rgd3d_plugin.engine' not in sys.modules
    cfg.load_from, cfg.work_dir = sys.argv[2], sys.argv[3]
    cfg.randomness = dict(seed=1)  # another initialisation: only the checkpoint can make the predictions equal
    cfg.test_evaluator[1]['out_file_path'] = sys.argv[4]
    metrics = Runner.from_cfg(cfg).test()
    print('METRICS ' + json.dumps({k: float(v) for k, v in metrics.items()}))
""")


def fresh_runner_test(config: str, checkpoint: str, work_dir: str, predictions: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-c", FRESH_RUNNER, config, checkpoint, work_dir, predictions],
                          capture_output=True, text=True, cwd=work_dir, env=env, timeout=600)


class _Payload:
    """Unpickling this object would create the marker file: a checkpoint that carries code."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return pathlib.Path.touch, (pathlib.Path(self.marker),)


@pytest.fixture(scope="module")
def trained(mmdet3d, tj4d_sample, tmp_path_factory):
    """Trains 2 iterations, validates and checkpoints in mmdet3d's Runner; returns (tmp, cfg file, metrics,
    predictions, checkpoint)."""
    from mmengine.runner import Runner

    tmp = tmp_path_factory.mktemp("runner")
    cfg, predictions = runner_config(tmp, tj4d_sample)
    runner = Runner.from_cfg(cfg)
    assert type(runner.model.voxel_encoder).__name__ == "PointGaussianEncoder"
    runner.train()
    metrics = runner.val()
    checkpoint = pathlib.Path(cfg.work_dir) / "iter_2.pth"
    assert checkpoint.is_file()
    cfg_file = tmp / "dumped_config.py"
    cfg.dump(str(cfg_file))
    with open(predictions, "rb") as f:
        return tmp, cfg_file, metrics, pickle.load(f), checkpoint


def test_runner_trains_validates_and_checkpoints(trained):
    _, _, metrics, predictions, checkpoint = trained
    car_keys = [k for k in metrics if "Car_3D" in k]
    assert car_keys, sorted(metrics)
    assert all(0.0 <= float(metrics[k]) <= 100.0 for k in car_keys)
    assert len(predictions) == FRAMES
    state = torch.load(checkpoint, map_location="cpu", weights_only=False)  # our own file, to inspect it
    assert state["meta"]["iter"] == 2
    assert any(k.startswith("voxel_encoder.") for k in state["state_dict"])
    assert "message_hub" in state  # the HistoryBuffer objects torch's weights_only loading must allow


def test_load_from_in_a_fresh_runner_with_only_custom_imports(trained):
    tmp, cfg_file, metrics, predictions, checkpoint = trained
    work = tmp / "fresh"
    work.mkdir()
    reloaded_file = tmp / "reloaded_predictions.pkl"
    proc = fresh_runner_test(str(cfg_file), str(checkpoint), str(work), str(reloaded_file))
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("METRICS ")][-1]
    assert json.loads(line[len("METRICS "):]) == pytest.approx({k: float(v) for k, v in metrics.items()})
    with open(reloaded_file, "rb") as f:
        reloaded = pickle.load(f)
    assert len(reloaded) == len(predictions) and sum(len(p["pred_instances_3d"]["scores_3d"]) for p in predictions)
    # The same weights in another process (another seed) give the same boxes, up to float32 rounding.
    for before, after in zip(predictions, reloaded):
        b, a = before["pred_instances_3d"], after["pred_instances_3d"]
        torch.testing.assert_close(a["scores_3d"], b["scores_3d"], rtol=1e-4, atol=1e-4)
        torch.testing.assert_close(a["bboxes_3d"].tensor, b["bboxes_3d"].tensor, rtol=1e-4, atol=1e-4)


def test_load_from_refuses_a_checkpoint_that_carries_code(trained):
    tmp, cfg_file, _, _, checkpoint = trained
    state = torch.load(checkpoint, map_location="cpu", weights_only=False)
    marker = tmp / "payload_ran"
    state["meta"]["payload"] = _Payload(str(marker))
    evil = tmp / "evil.pth"
    torch.save(state, evil)
    work = tmp / "evil_run"
    work.mkdir()
    proc = fresh_runner_test(str(cfg_file), str(evil), str(work), str(tmp / "unused.pkl"))
    assert proc.returncode != 0
    assert not marker.exists(), "loading the checkpoint ran the code it carried"
    assert "plain checkpoint" in proc.stderr, proc.stderr[-3000:]
