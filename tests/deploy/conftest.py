"""Fixtures of the deployment tests: exported packages (one export each per session: AOTInductor compiles for
about a minute on 2 cores; tests/parallel.py keeps their users on one xdist worker). The quick demo's
checkpoint is tests/conftest.py's `demo_checkpoint`. The helpers are in helpers.py."""
import pytest
import torch

from tests.deploy.helpers import DEMO_CONFIG, PILLAR_CONFIG, run_tool


@pytest.fixture(scope="session")
def demo_package(demo_checkpoint, tmp_path_factory):
    """The demo checkpoint exported by tools/export.py (fp32), and the tool's output."""
    path = tmp_path_factory.mktemp("export") / "rgd3d_demo.pt2"
    stdout = run_tool("export.py", DEMO_CONFIG, demo_checkpoint, "--out", path)
    return path, stdout


@pytest.fixture(scope="session")
def pillar_model_and_package(tmp_path_factory):
    """configs/demo/pillar_demo.py with seeded random weights (the demo trains only RGD3D), exported; with the
    export's rewrites applied to the returned model (`rewrite_for_export`).

    Random weights give near-constant heatmaps: every score lies within 2e-4 of the 0.1 threshold, with
    groups of 30 exactly equal ones, so the greedy NMS's choice among them follows the last bit of rounding.
    The boxes are compared with the same function as the package computes, then; that the rewrites keep the
    head's maps is tested on their own (test_rewrite.py), and the trained demo package is compared
    with the original model."""
    from rgd3d_plugin.apis import init_detector
    from rgd3d_plugin.apis.pipeline import FramePipeline
    from rgd3d_plugin.deploy.export import export_detector
    from rgd3d_plugin.deploy.preprocess import PointPreprocess
    from rgd3d_plugin.deploy.rewrite import rewrite_for_export

    torch.manual_seed(0)
    model = init_detector(str(PILLAR_CONFIG))
    path = tmp_path_factory.mktemp("export") / "pillar_demo.pt2"
    preprocess = PointPreprocess.from_transforms(FramePipeline(model.cfg, note_no_calib=False).transforms)
    export_detector(model, preprocess, str(path), model.dataset_meta["classes"])
    return rewrite_for_export(model), path
