"""Fixtures of the deployment tests: the quick demo's checkpoint, exported packages (one export each per
session: AOTInductor compiles for minutes on 2 cores) and the parity check."""
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import torch

REPO = pathlib.Path(__file__).resolve().parents[2]
DEMO_CONFIG = REPO / "configs" / "demo" / "rgd3d_demo.py"
PILLAR_CONFIG = REPO / "configs" / "demo" / "pillar_demo.py"
REAL_FRAMES = ("00549", "01047", "01201")


def run_tool(name, *args, timeout=1200):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, str(REPO / "tools" / name), *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout


@pytest.fixture(scope="session")
def demo_dir(tmp_path_factory):
    """RGD3D_DEMO_DIR (a finished `python tools/demo.py --quick`, as CI sets it), else a fresh quick demo."""
    given = os.environ.get("RGD3D_DEMO_DIR")
    if given and (pathlib.Path(given) / "metrics.json").is_file():
        return pathlib.Path(given)
    work_dir = tmp_path_factory.mktemp("demo")
    run_tool("demo.py", "--quick", "--work-dir", work_dir, timeout=1200)
    return work_dir


@pytest.fixture(scope="session")
def demo_checkpoint(demo_dir):
    return pathlib.Path((demo_dir / "train" / "last_checkpoint").read_text().strip())


@pytest.fixture(scope="session")
def demo_package(demo_checkpoint, tmp_path_factory):
    """The demo checkpoint exported by tools/export.py (fp32), and the tool's output."""
    path = tmp_path_factory.mktemp("export") / "rgd3d_demo.pt2"
    stdout = run_tool("export.py", DEMO_CONFIG, demo_checkpoint, "--out", path)
    return path, stdout


@pytest.fixture(scope="session")
def pillar_model_and_package(tmp_path_factory):
    """configs/demo/pillar_demo.py with seeded random weights (the demo trains only RGD3D), exported."""
    from rgd3d_plugin.apis import init_detector
    from rgd3d_plugin.apis.pipeline import config_test_pipeline
    from rgd3d_plugin.deploy.export import export_detector
    from rgd3d_plugin.deploy.preprocess import PointPreprocess

    torch.manual_seed(0)
    model = init_detector(str(PILLAR_CONFIG))
    path = tmp_path_factory.mktemp("export") / "pillar_demo.pt2"
    export_detector(model, PointPreprocess.from_pipeline(config_test_pipeline(model.cfg)), str(path),
                    model.dataset_meta["classes"])
    return model, path


def raw_frame(path) -> torch.Tensor:
    return torch.from_numpy(np.fromfile(path, dtype=np.float32).reshape(-1, 7))


def real_frames(shared_data):
    folder = shared_data / "vod_example" / "radar" / "training" / "velodyne"
    if not folder.is_dir():
        pytest.skip(f"VoD sample frames not found at {folder}")
    return [folder / f"{frame}.bin" for frame in REAL_FRAMES]


def synthetic_frames(demo_dir, count=20):
    """Raw (uncropped) point files of the demo's synthetic VoD set."""
    folder = demo_dir / "data" / "synthetic_vod" / "radar_5_scans" / "training" / "velodyne"
    files = sorted(folder.glob("*.bin"))[:count]
    assert len(files) == count, folder
    return files


def canonical(boxes, scores, labels):
    """Predictions sorted by (label, score descending, x, y), as numpy (the order of equal scores is the kernels')."""
    boxes, scores, labels = (np.asarray(t.detach().cpu() if torch.is_tensor(t) else t) for t in (boxes, scores, labels))
    order = np.lexsort((boxes[:, 1], boxes[:, 0], -scores, labels))
    return boxes[order], scores[order], labels[order]


def assert_parity(got, want, where):
    """The parity tolerances: the same boxes, centres and sizes within 1e-4 m, yaw within 1e-4 rad, scores
    within 1e-5, the same labels."""
    (b, s, lab), (wb, ws, wl) = canonical(*got), canonical(*want)
    assert len(b) == len(wb), f"{where}: {len(b)} boxes vs {len(wb)}"
    assert np.array_equal(lab, wl), where
    np.testing.assert_allclose(b[:, :6], wb[:, :6], rtol=0, atol=1e-4, err_msg=where)
    yaw = (b[:, 6] - wb[:, 6] + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(yaw).max(initial=0) <= 1e-4, where
    np.testing.assert_allclose(s, ws, rtol=0, atol=1e-5, err_msg=where)


def eager(model, points):
    from rgd3d_plugin.apis import inference_detector

    inst = inference_detector(model, points).pred_instances_3d
    return inst.bboxes_3d, inst.scores_3d, inst.labels_3d
