"""torch.export of the paper's configs and the demo's (RGD3D and CenterPoint-Pillar, fp32 and bf16) with a
dynamic number of points: the traced program gives the eager boxes for other point counts than the example's."""
import pytest
import torch

from rgd3d_plugin.apis import init_detector
from rgd3d_plugin.apis.pipeline import FramePipeline
from rgd3d_plugin.deploy.export import example_points, export_program
from rgd3d_plugin.deploy.graph import DetectorGraph
from rgd3d_plugin.deploy.preprocess import PointPreprocess
from rgd3d_plugin.precision import to_bf16_convolutions
from tests import REPO_ROOT
from tests.deploy.helpers import assert_parity

CONFIGS = ["configs/rgd3d/rgd3d_vod.py", "configs/rgd3d/rgd3d_tj4d.py",
           "configs/centerpoint_pillar/centerpoint_pillar_vod.py",
           "configs/centerpoint_pillar/centerpoint_pillar_tj4d.py"]


def _traced_and_eager(config, bf16=False):
    torch.manual_seed(0)
    model = init_detector(str(REPO_ROOT / config))
    if bf16:
        to_bf16_convolutions(model)
    preprocess = PointPreprocess.from_transforms(FramePipeline(model.cfg, note_no_calib=False).transforms)
    graph = DetectorGraph(model).eval()
    frame = preprocess(example_points(preprocess, 400, seed=1))
    return export_program(graph, frame).module(), graph, frame


@pytest.mark.slow
@pytest.mark.parametrize("config", CONFIGS)
@torch.no_grad()
def test_paper_configs_export_with_a_dynamic_point_count(config):
    traced, graph, frame = _traced_and_eager(config)
    for n in (len(frame), 1, 57):
        assert_parity(traced(frame[:n]), graph(frame[:n]), f"{config}, {n} points")


@pytest.mark.slow
@pytest.mark.parametrize("config", ["configs/demo/rgd3d_demo.py", "configs/demo/pillar_demo.py"])
@torch.no_grad()
def test_bf16_detectors_export(config):
    traced, graph, frame = _traced_and_eager(config, bf16=True)
    for n in (len(frame), 57):
        got, want = traced(frame[:n]), graph(frame[:n])
        assert len(got) == len(want) > 0, f"{config}, {n} points: {len(got)} outputs, eager {len(want)}"
        assert all(torch.equal(g, w) for g, w in zip(got, want)), f"{config}, {n} points"
