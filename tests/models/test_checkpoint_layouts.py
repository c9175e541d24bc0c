"""Checkpoint conversion: the authors' layout (ref §31) and mmdet3d 1.x's map onto our models strictly, and
a model written in either layout and converted back predicts exactly as before."""
import copy
import pathlib

import numpy as np
import pytest
import torch
from mmengine.config import Config
from mmengine.logging import HistoryBuffer
from mmengine.runner import load_checkpoint

from rgd3d_plugin.models.checkpoint_layouts import CheckpointLayoutError, convert_state_dict, extract_state_dict
from rgd3d_plugin.registry import MODELS
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT
from tests.models.det_helpers import small_config_model
from tests.models.mmdet3d_configs import centerpoint_pillar, detector_layout

CONFIGS = REPO_ROOT / "configs"
PC_RANGE = [0.0, -5.12, -3.0, 10.24, 5.12, 2.0]
# ref §31, written out: the authors' encoder modules under pts_encoder., by our module under pts_voxel_encoder.
AUTHORS_NAMES = {"lfa.linear": "pts_proj", "gfa.input_proj": "pts_proj2",
                 "gfa.norm1": "global_feature_aggragate.norm1", "gfa.q_proj": "global_feature_aggragate.q_mlp",
                 "gfa.k_proj": "global_feature_aggragate.k_mlp", "gfa.v_proj": "global_feature_aggragate.v_mlp",
                 "gfa.norm2": "global_feature_aggragate.norm2", "gfa.ffn.0": "global_feature_aggragate.ffn.0",
                 "gfa.ffn.2": "global_feature_aggragate.ffn.2", "attributes.linear": "gaussian_net"}


def in_authors_layout(state):
    out = {}
    for key, value in state.items():
        if key.startswith("pts_voxel_encoder."):
            module, _, param = key[len("pts_voxel_encoder."):].rpartition(".")
            key = f"pts_encoder.{AUTHORS_NAMES[module]}.{param}"
        out[key] = value.clone()
    return out


def perturbed(model, seed):
    """Every parameter and BN statistic away from its initial value, so a mis-mapped tensor shows."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, t in model.state_dict().items():
            if t.is_floating_point():
                t.add_(torch.rand(t.shape, generator=gen) * 0.1 + (0.5 if name.endswith("running_var") else 0.0))
    return model.eval()


def frames(seed, channels=7):
    gen = torch.Generator().manual_seed(seed)
    out = []
    for n in (120, 60):
        xyz = torch.rand(n, 3, generator=gen) * torch.tensor([10.0, 10.0, 4.0]) + torch.tensor([0.1, -5.0, -2.9])
        out.append(torch.cat([xyz, torch.randn(n, channels - 3, generator=gen)], 1))
    return out


def outputs(model, points):
    with torch.no_grad():
        return torch.utils._pytree.tree_leaves(model(dict(points=points), mode="tensor"))


@pytest.mark.parametrize("name, channels", [("rgd3d/rgd3d_vod.py", 7), ("rgd3d/rgd3d_tj4d.py", 8)])
def test_the_paper_models_take_the_authors_layout_with_ref_31_shapes(name, channels):
    model = MODELS.build(Config.fromfile(str(CONFIGS / name)).model)
    state = in_authors_layout(model.state_dict())
    assert state["pts_encoder.pts_proj.weight"].shape == (64, channels + 3)
    assert state["pts_encoder.pts_proj2.weight"].shape == (64, channels)
    assert state["pts_encoder.gaussian_net.weight"].shape == (3 + 3 + 4 + 1 + 64, 3 + channels + 128)
    assert state["pts_encoder.global_feature_aggragate.ffn.2.weight"].shape == (64, 64)
    assert state["pts_bev_proj.weight"].shape[2:] == (1, 1) and "pts_bbox_head.shared_conv.bn.running_var" in state
    model.load_state_dict(convert_state_dict(state, "authors", model.state_dict()), strict=True)


def test_authors_layout_round_trip_predicts_identically():
    source = perturbed(small_config_model(CONFIGS / "_base_/models/rgd3d_vod.py", PC_RANGE, [0.16, 0.16, 5],
                                          [64, 64, 1]), seed=1)
    target = small_config_model(CONFIGS / "_base_/models/rgd3d_vod.py", PC_RANGE, [0.16, 0.16, 5], [64, 64, 1]).eval()
    authors = in_authors_layout(source.state_dict())
    assert not any(k.startswith("pts_voxel_encoder.") for k in authors) and "pts_bev_proj.bias" in authors
    target.load_state_dict(convert_state_dict(authors, "authors", target.state_dict()), strict=True)
    points = frames(2)
    for got, want in zip(outputs(target, points), outputs(source, points)):
        assert torch.equal(got, want)


def _small_centerpoint():
    cfg = centerpoint_pillar("circle")
    small = [-12.8, -12.8, -5.0, 12.8, 12.8, 3.0]  # a 128 x 128 pillar grid: same layers, less work
    cfg["data_preprocessor"]["voxel_layer"]["point_cloud_range"] = small
    cfg["pts_voxel_encoder"]["point_cloud_range"] = small
    cfg["pts_middle_encoder"]["output_shape"] = (128, 128)
    cfg["pts_bbox_head"]["bbox_coder"]["pc_range"] = small[:2]
    cfg["train_cfg"]["pts"].update(grid_size=[128, 128, 1], point_cloud_range=small)
    cfg["test_cfg"]["pts"]["pc_range"] = small[:2]
    return cfg


def test_mmdet3d_layout_round_trip_predicts_identically():
    cfg = _small_centerpoint()
    torch.manual_seed(0)
    source = perturbed(MODELS.build(cfg), seed=3)
    # What mmdet3d's CenterPoint saves: its own key names (derived from its module structure).
    saved = {key: source.state_dict()[key].clone() for key in detector_layout(cfg)}
    checkpoint = dict(meta=dict(mmdet3d_version="1.4.0"), state_dict=saved)
    torch.manual_seed(1)
    target = MODELS.build(copy.deepcopy(cfg)).eval()
    target.load_state_dict(convert_state_dict(extract_state_dict(checkpoint), "mmdet3d", target.state_dict()))
    gen = torch.Generator().manual_seed(4)
    points = [torch.cat([torch.rand(400, 3, generator=gen) * 24 - 12, torch.rand(400, 2, generator=gen)], 1)]
    data = target.data_preprocessor(dict(inputs=dict(points=points)))
    with torch.no_grad():
        for got, want in zip(torch.utils._pytree.tree_leaves(target(data["inputs"], mode="tensor")),
                             torch.utils._pytree.tree_leaves(source(data["inputs"], mode="tensor"))):
            assert torch.equal(got, want)


def tool_main():
    return load_script(REPO_ROOT / "tools" / "convert_checkpoint.py").main


@pytest.fixture(scope="module")
def demo_state():
    torch.manual_seed(0)
    model = MODELS.build(Config.fromfile(str(CONFIGS / "demo/rgd3d_demo.py")).model)
    return model.state_dict()


def test_mapping_errors_name_the_first_problem(demo_state):
    authors = in_authors_layout(demo_state)
    with pytest.raises(CheckpointLayoutError, match=r"'pts_encoder.attention.weight': 'attention' is not a "
                                                    r"module of the authors' encoder"):
        convert_state_dict(dict(authors, **{"pts_encoder.attention.weight": torch.zeros(1)}), "authors", demo_state)
    with pytest.raises(CheckpointLayoutError, match=r"'pts_bbox_head.task_heads.0.iou.1.weight' .* has no place"):
        convert_state_dict(dict(authors, **{"pts_bbox_head.task_heads.0.iou.1.weight": torch.zeros(1)}), "authors",
                           demo_state)
    missing = {k: v for k, v in authors.items() if k != "pts_bev_proj.bias"}
    with pytest.raises(CheckpointLayoutError, match=r"fills no 'pts_bev_proj.bias' \(1 target key"):
        convert_state_dict(missing, "authors", demo_state)
    wrong = dict(authors, **{"pts_bev_proj.bias": torch.zeros(7)})
    with pytest.raises(CheckpointLayoutError, match=r"'pts_bev_proj.bias' has shape \(7,\) but the model's"):
        convert_state_dict(wrong, "authors", demo_state)
    with pytest.raises(CheckpointLayoutError, match=r"'pts_encoder.pts_proj.weight' \(as "
                                                    r"'pts_encoder.pts_proj.weight'\) has no place"):
        convert_state_dict(authors, "mmdet3d", demo_state)  # the authors' names are not mmdet3d's
    with pytest.raises(CheckpointLayoutError, match="layout must be one of"):
        convert_state_dict(authors, "mmdet3d_0.17", demo_state)
    with pytest.raises(CheckpointLayoutError, match="'epoch' is a int, not a tensor; a full checkpoint keeps"):
        extract_state_dict(dict(authors, epoch=24))
    with pytest.raises(CheckpointLayoutError, match="has no state dict"):
        extract_state_dict(dict(state_dict={}))


def test_tool_writes_a_strictly_loadable_mmengine_checkpoint(tmp_path, demo_state):
    main = tool_main()
    config = str(CONFIGS / "demo/rgd3d_demo.py")
    source = tmp_path / "RadarGaussianDet3D_vod.pth"
    torch.save(dict(meta=dict(epoch=24, CLASSES=("Car", "Pedestrian", "Cyclist")),
                    state_dict=in_authors_layout(demo_state)), source)
    out = tmp_path / "converted" / "rgd3d_vod.pth"
    main(["--from", "authors", config, str(source), str(out)])
    checkpoint = torch.load(out, weights_only=True)
    assert checkpoint["meta"]["converted_from"] == "authors" and list(checkpoint["state_dict"]) == list(demo_state)
    model = MODELS.build(Config.fromfile(config).model)
    load_checkpoint(model, str(out), strict=True)
    assert all(torch.equal(model.state_dict()[k], v) for k, v in demo_state.items())
    with pytest.raises(SystemExit, match="exists; pass --overwrite"):
        main(["--from", "authors", config, str(source), str(out)])
    main(["--from", "authors", config, str(source), str(out), "--overwrite"])
    with pytest.raises(SystemExit, match="OUTPUT must not be INPUT"):
        main(["--from", "authors", config, str(source), str(source), "--overwrite"])
    with pytest.raises(SystemExit, match="has no place in the target model"):
        main(["--from", "mmdet3d", config, str(source), str(tmp_path / "other.pth")])
    assert not (tmp_path / "other.pth").exists() and sorted(p.name for p in (tmp_path / "converted").iterdir()) == [
        "rgd3d_vod.pth"]


def test_tool_reads_a_runner_checkpoint_with_its_message_hub(tmp_path, demo_state):
    """mmengine Runners save HistoryBuffers of numpy scalars; the converter's safe loader accepts them."""
    history = HistoryBuffer()
    history.update(np.float64(0.25))
    source = tmp_path / "epoch_24.pth"
    torch.save(dict(meta=dict(epoch=24), state_dict=in_authors_layout(demo_state),
                    message_hub=dict(log_scalars={"train/loss": history})), source)
    out = tmp_path / "converted.pth"
    tool_main()(["--from", "authors", str(CONFIGS / "demo/rgd3d_demo.py"), str(source), str(out)])
    converted = torch.load(out, weights_only=True)["state_dict"]
    assert all(torch.equal(converted[k], v) for k, v in demo_state.items())


def test_tool_refuses_pickled_objects_and_broken_files(tmp_path):
    main = tool_main()
    config = str(CONFIGS / "demo/rgd3d_demo.py")
    unsafe = tmp_path / "unsafe.pth"
    torch.save(dict(state_dict={}, meta=dict(hook=pathlib.PurePosixPath("x"))), unsafe)
    with pytest.raises(SystemExit, match=r"unsafe.pth is not a plain checkpoint: its pickle needs "
                                         r"`pathlib.PurePosixPath`.*--allow-unsafe-checkpoints"):
        main(["--from", "authors", config, str(unsafe), str(tmp_path / "out.pth")])
    assert not (tmp_path / "out.pth").exists()
    broken = tmp_path / "broken.pth"
    broken.write_bytes(b"not a checkpoint")
    with pytest.raises(SystemExit, match="is not a readable torch checkpoint"):
        main(["--from", "authors", config, str(broken), str(tmp_path / "out.pth")])
    with pytest.raises(SystemExit, match="missing.pth can not be found"):
        main(["--from", "authors", config, str(tmp_path / "missing.pth"), str(tmp_path / "out.pth")])
