"""A whole mmdet3d CenterPoint-Pillar checkpoint in the plugin's RadarGaussianDet3D: built from the same model
dict (type `rgd3d_plugin.RadarGaussianDet3D`), loaded strictly (directly, and through
tools/convert_checkpoint.py as docs/drop_in.md shows), it gives mmdet3d's predictions on the real VoD frames."""
import subprocess
import sys

import pytest
import torch

from tests import REPO_ROOT
from tests.interop.interop_configs import (
    CENTERPOINT,
    VOD_CLASSES,
    VOD_TO_NUSCENES,
    build_in_mmdet3d_scope,
    centerpoint_on_vod,
    load_config,
)
from tests.interop.interop_frames import VOD_POINT_DIMS, VOD_RANGE, mmdet3d_batch, vod_frame_paths
from tests.interop.interop_parity import assert_same_detections, randomize_batch_norms


@pytest.fixture(scope="module")
def centerpoint(mmdet3d, tmp_path_factory):
    """(model dict, mmdet3d's CenterPoint with non-trivial weights, its checkpoint file)."""
    tmp = tmp_path_factory.mktemp("checkpoint")
    model_cfg = centerpoint_on_vod(load_config(CENTERPOINT, tmp))
    torch.manual_seed(0)
    theirs = build_in_mmdet3d_scope(model_cfg)
    theirs.init_weights()
    randomize_batch_norms(theirs)
    checkpoint = tmp / "centerpoint_pillar_mmdet3d.pth"
    torch.save(dict(meta=dict(mmdet3d_version=mmdet3d.__version__), state_dict=theirs.state_dict()), checkpoint)
    return model_cfg, theirs.eval(), checkpoint


def ours_from(model_cfg: dict):
    ours = build_in_mmdet3d_scope(dict(model_cfg, type="rgd3d_plugin.RadarGaussianDet3D"))
    assert type(ours).__name__ == "RadarGaussianDet3D" and type(ours).__module__.startswith("rgd3d_plugin.")
    return ours


def vod_batch(vod_example):
    return mmdet3d_batch(vod_frame_paths(vod_example), VOD_POINT_DIMS, VOD_RANGE, VOD_CLASSES, VOD_TO_NUSCENES,
                         box_dim=9)


def assert_same_predictions(theirs, ours, vod_example):
    with torch.no_grad():
        expected = theirs.test_step(vod_batch(vod_example))
        got = ours.eval().test_step(vod_batch(vod_example))
    assert len(expected) == len(got) == 3
    compared = sum(assert_same_detections(e.pred_instances_3d, g.pred_instances_3d, box_columns=9)
                   for e, g in zip(expected, got))
    assert compared > 0


def test_mmdet3d_state_dict_loads_strictly_and_predicts_the_same(centerpoint, vod_example):
    model_cfg, theirs, _ = centerpoint
    ours = ours_from(model_cfg)
    ours.load_state_dict(theirs.state_dict(), strict=True)
    assert_same_predictions(theirs, ours, vod_example)


def test_converted_mmdet3d_checkpoint_loads_strictly(centerpoint, vod_example, tmp_path):
    from mmengine.config import Config
    from mmengine.runner import load_checkpoint

    model_cfg, theirs, checkpoint = centerpoint
    plugin_config = tmp_path / "centerpoint_pillar_vod_plugin.py"  # the same model, in the plugin's detector
    Config(dict(model=dict(model_cfg, type="rgd3d_plugin.RadarGaussianDet3D"))).dump(str(plugin_config))
    converted = tmp_path / "converted.pth"
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "convert_checkpoint.py"), "--from", "mmdet3d",
                           str(plugin_config), str(checkpoint), str(converted)], capture_output=True, text=True,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    ours = ours_from(model_cfg)
    load_checkpoint(ours, str(converted), map_location="cpu", strict=True)
    assert_same_predictions(theirs, ours, vod_example)
