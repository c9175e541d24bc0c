"""The paper's models (and the pillar baselines) run loss and predict on the real sample frames of
../shared/data on CPU: the full-size VoD model once, the others with 16-channel layers on the real grids."""

import pytest
import torch
from mmengine.config import Config

from rgd3d_plugin.registry import MODELS
from tests import REPO_ROOT
from tests.models.det_helpers import load_real_frame, make_sample, narrow_layers, small_config_model

CONFIGS = REPO_ROOT / "configs"
VOD_RANGE = [0, -25.6, -3, 51.2, 25.6, 2]
TJ4D_RANGE = [0, -39.68, -4, 69.12, 39.68, 2]


def _model(cfg_name, narrow=True):
    cfg = Config.fromfile(str(CONFIGS / "_base_" / "models" / cfg_name)).model
    if narrow:
        narrow_layers(cfg)
    torch.manual_seed(0)
    model = MODELS.build(cfg)
    model.init_weights()
    return model


def _run(model, frames):
    points = [p for p, _ in frames]
    samples = [s for _, s in frames]
    data = model.data_preprocessor(dict(inputs=dict(points=points), data_samples=samples), True)
    model.train()
    with torch.no_grad():
        losses = model(**data, mode="loss")
    assert losses and all(torch.isfinite(v) for v in losses.values()), losses
    model.eval()
    with torch.no_grad():
        data = model.data_preprocessor(dict(inputs=dict(points=points), data_samples=samples), False)
        out = model(**data, mode="predict")
    for sample in out:
        pred = sample.pred_instances_3d
        assert pred.bboxes_3d.shape[1] == 7 and torch.isfinite(pred.bboxes_3d).all()
        assert pred.scores_3d.shape == pred.labels_3d.shape == pred.bboxes_3d.shape[:1]
    return losses


@pytest.mark.slow
def test_vod_full_size_model(vod_example):
    frames = [load_real_frame(vod_example / "radar" / "training", "00549", 7, ["Car", "Pedestrian", "Cyclist"],
                              VOD_RANGE)]
    model = _model("rgd3d_vod.py", narrow=False)
    assert model.pts_bbox_head.in_channels == 256
    losses = _run(model, frames)
    assert set(losses) == {f"task{t}.loss_{k}" for t in range(3) for k in ("heatmap", "bbox", "gaussian")}


@pytest.mark.parametrize("cfg_name", ["rgd3d_vod.py", "centerpoint_pillar_vod.py"])
def test_vod_sample_frames(vod_example, cfg_name):
    training = vod_example / "radar" / "training"
    frames = [load_real_frame(training, f, 7, ["Car", "Pedestrian", "Cyclist"], VOD_RANGE) for f in ("00549", "01047")]
    assert sum(len(s.gt_instances_3d) for _, s in frames) > 0  # pedestrians and cyclists
    losses = _run(_model(cfg_name), frames)
    assert any(v > 0 for k, v in losses.items() if "loss_bbox" in k)


@pytest.mark.parametrize("cfg_name", ["rgd3d_tj4d.py", "centerpoint_pillar_tj4d.py"])
def test_tj4d_sample_frame(tj4d_sample, cfg_name):
    frames = [load_real_frame(tj4d_sample / "training", "070070", 8, ["Car", "Pedestrian", "Cyclist", "Truck"],
                              TJ4D_RANGE)]
    assert len(frames[0][1].gt_instances_3d) > 0  # cars
    losses = _run(_model(cfg_name), frames)
    assert losses["task0.loss_bbox"] > 0


@pytest.mark.parametrize("cfg_name", ["rgd3d_vod.py", "centerpoint_pillar_vod.py"])
def test_empty_and_single_point_frames_with_the_real_encoders(cfg_name):
    """A batch of empty frames trains and predicts nothing; a lone point is fine too."""
    model = small_config_model(CONFIGS / "_base_" / "models" / cfg_name, [0, -5.12, -3, 10.24, 5.12, 2],
                               [0.16, 0.16, 5], [64, 64, 1])
    empty = torch.zeros(0, 7)
    one = torch.tensor([[5.0, 1.0, -0.5, -10.0, -2.0, 0.0, 0.0]])
    box = [[5.0, 1.0, -1.5, 4.0, 1.8, 1.5, 0.3]]
    for points, boxes, labels in (([empty, empty], [[], []], [[], []]), ([one, empty], [box, []], [[0], []])):
        samples = [make_sample(b, lab) for b, lab in zip(boxes, labels)]
        data = model.data_preprocessor(dict(inputs=dict(points=points), data_samples=samples), True)
        model.train()
        losses = model(**data, mode="loss")
        assert all(torch.isfinite(v) for v in losses.values()), losses
        sum(losses.values()).backward()
        model.eval()
        with torch.no_grad():
            out = model(**model.data_preprocessor(dict(inputs=dict(points=points), data_samples=samples), False),
                        mode="predict")
        assert out[1].pred_instances_3d.bboxes_3d.shape == (0, 7)
        if points[0].shape[0] == 0:
            assert out[0].pred_instances_3d.bboxes_3d.shape == (0, 7)


def test_data_preprocessor_voxelizes_with_batch_index():
    from rgd3d_plugin.models.data_preprocessor import Det3DDataPreprocessor
    pre = Det3DDataPreprocessor(voxel=True, voxel_layer=dict(voxel_size=[0.16, 0.16, 5], point_cloud_range=VOD_RANGE,
                                                             max_num_points=10, max_voxels=(100, 200)))
    frames = [torch.tensor([[1.0, 0.0, 0.0, 1, 2, 3, 0], [1.05, 0.05, 0.0, 4, 5, 6, 0]]),
              torch.tensor([[2.0, -1.0, 0.0, 7, 8, 9, 0]]), torch.zeros(0, 7)]
    vox = pre(dict(inputs=dict(points=frames), data_samples=[None] * 3))["inputs"]["voxels"]
    assert vox["coors"].tolist() == [[0, 0, 160, 6], [1, 0, 153, 12]]  # (batch, z, y, x)
    assert vox["num_points"].tolist() == [2, 1] and vox["voxels"].shape == (2, 10, 7)
    with pytest.raises(ValueError, match="voxel=True needs voxel_layer"):
        Det3DDataPreprocessor(voxel=True)
