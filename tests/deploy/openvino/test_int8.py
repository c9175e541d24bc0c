"""int8 (NNCF) and bf16 against fp32 in OpenVINO, on the head's maps at fixed cells: the cells that fp32's heatmap
selects, on synthetic and the three real VoD frames (the CI checkpoint is too weakly trained for box-level
comparisons: a score change swaps a box for its neighbour's). Also: the export's ignored scope and report, and
calibration that gives the same model twice."""
import copy
import json
import shutil

import numpy as np
import pytest
import torch

from tests.deploy.helpers import DEMO_CONFIG, raw_frame, real_frames, synthetic_frames
from tests.deploy.openvino.conftest import CALIBRATION_FRAMES
from tests.no_skip import skip_machine_lacks

pytestmark = pytest.mark.slow

# int8 against fp32 at fp32's TOP_CELLS highest heatmap cells per frame, on the quick demo's checkpoint (20
# synthetic and the 3 real frames): at most 0.080 on the heatmap logits (magnitude 2 to 5) and 0.088 on the
# other maps. The bounds are about 3x those. bf16 (where the CPU has it) keeps 8 significant bits of every
# layer, within the same bounds.
HEATMAP_LOGIT_BOUND = 0.25
MAP_BOUND = 0.25
TOP_CELLS = 100  # per frame: fp32's highest heatmap cells over every class


@pytest.fixture(scope="module")
def demo_model(demo_checkpoint):
    from rgd3d_plugin.apis import init_detector

    return init_detector(str(DEMO_CONFIG), str(demo_checkpoint))


def _bev_maps(model, paths):
    from rgd3d_plugin.apis.pipeline import FramePipeline
    from rgd3d_plugin.deploy.int8 import bev_maps

    pipeline = FramePipeline(model.cfg, note_no_calib=False)
    frames = [pipeline(raw_frame(p).numpy())["inputs"]["points"].numpy() for p in paths]
    return bev_maps(model, frames)


def _dense(folder, precision="f32"):
    import openvino as ov

    compiled = ov.Core().compile_model(str(folder / "dense.xml"), "CPU", {"INFERENCE_PRECISION_HINT": precision})
    return lambda x: [np.asarray(v, np.float64) for v in compiled(x).values()]


def _worst_errors(want_fn, got_fn, maps, names):
    """The largest |got - want| over fp32's TOP_CELLS cells per frame, for the heatmap logits and the other maps."""
    worst = dict(heatmap=0.0, other=0.0)
    for bev in maps:
        want, got = want_fn(bev), got_fn(bev)
        heat = np.concatenate([w.reshape(w.shape[1], -1) for w, n in zip(want, names) if n == "heatmap"]).max(0)
        cells = np.argsort(-heat)[:TOP_CELLS]
        for w, g, name in zip(want, got, names):
            err = np.abs(g - w).reshape(w.shape[1], -1)[:, cells].max()
            key = "heatmap" if name == "heatmap" else "other"
            worst[key] = max(worst[key], float(err))
    return worst


def _map_names(model):
    """The names of the dense model's outputs: per task, the head's keys sorted (deploy/int8._FlatDense)."""
    return [key for task in model.pts_bbox_head.task_heads for key in sorted(task.heads)]


@pytest.fixture(scope="module")
def frames_maps(demo_model, demo_dir, vod_example):
    """The eager BEV maps of 20 synthetic and the 3 real frames, and the names of the dense model's outputs."""
    return _bev_maps(demo_model, synthetic_frames(demo_dir, 20) + real_frames(vod_example)), _map_names(demo_model)


def test_int8_head_maps_stay_within_bounds_of_fp32_and_the_bound_catches_a_bad_calibration(
        openvino_fp32, openvino_int8, frames_maps):
    import nncf
    import openvino as ov

    maps, names = frames_maps
    fp32 = _dense(openvino_fp32[0])
    worst = _worst_errors(fp32, _dense(openvino_int8[0]), maps, names)
    assert worst["heatmap"] <= HEATMAP_LOGIT_BOUND and worst["other"] <= MAP_BOUND, worst
    assert worst["heatmap"] > 0 and worst["other"] > 0  # int8 arithmetic really ran
    # A real error: the same quantization calibrated on maps a tenth as bright (the activations then clip at a
    # tenth of their range), which the bounds must reject.
    model = ov.Core().read_model(str(openvino_fp32[0] / "dense.xml"))
    bad = nncf.quantize(model, nncf.Dataset([m * 0.1 for m in maps[:8]]), subset_size=8)
    compiled = ov.Core().compile_model(bad, "CPU", {"INFERENCE_PRECISION_HINT": "f32"})
    worst = _worst_errors(fp32, lambda x: [np.asarray(v, np.float64) for v in compiled(x).values()], maps, names)
    assert worst["heatmap"] > HEATMAP_LOGIT_BOUND or worst["other"] > MAP_BOUND, worst


def test_the_int8_export_reports_its_calibration_and_ignored_scope(openvino_int8):
    folder, stdout = openvino_int8
    manifest = json.loads((folder / "rgd3d_model.json").read_text())
    report = manifest["int8"]
    assert manifest["precision"] == "int8" and report["calibration_frames"] == CALIBRATION_FRAMES
    assert f"int8: {CALIBRATION_FRAMES} calibration frames; kept in float:" in stdout
    rows = report["sensitivity"]
    xml = (folder / "detector.xml").read_text()
    assert len(rows) == xml.count('type="Convolution"') + xml.count('type="ConvolutionBackpropData"')
    measured = [row for row in rows if "gain" in row]
    assert len(measured) == 8 and all(row["error"] == pytest.approx(report["all_int8_error"] - row["gain"])
                                      for row in measured)
    # The rule, applied to the table: the convolutions kept in float are the measured ones that remove at least
    # a tenth of the all-int8 error, most helpful first, at most three.
    ranked = sorted(measured, key=lambda row: (-row["gain"], row["index"]))
    want = [row["name"] for row in ranked if row["gain"] >= 0.1 * report["all_int8_error"]][:3]
    assert len(report["float_convolutions"]) == len(want)
    assert 'type="FakeQuantize"' in xml and report["fake_quantize_nodes"] == xml.count('type="FakeQuantize"')


def _without_names(report):
    return dict(report, float_convolutions=None,
                sensitivity=[{k: v for k, v in row.items() if k != "name"} for row in report["sensitivity"]])


def test_calibration_gives_the_same_model_twice(demo_model, demo_dir, openvino_int8, tmp_path):
    """The export's int8 folder and a second export's conversion and quantization, from the same checkpoint and
    train frames, give the same report and the same outputs, bit for bit."""
    import openvino as ov

    from rgd3d_plugin.apis.calibration import calibration_frames
    from rgd3d_plugin.apis.pipeline import FramePipeline
    from rgd3d_plugin.deploy.export import example_points
    from rgd3d_plugin.deploy.graph import DetectorGraph
    from rgd3d_plugin.deploy.int8 import quantize_detector
    from rgd3d_plugin.deploy.openvino.ops_library import ops_library_path
    from rgd3d_plugin.deploy.openvino_export import convert
    from rgd3d_plugin.deploy.preprocess import PointPreprocess

    cfg = copy.deepcopy(demo_model.cfg)
    cfg.train_dataloader.dataset.data_root = str(demo_dir / "data" / "synthetic_vod")
    frames = calibration_frames(cfg, CALIBRATION_FRAMES)
    preprocess = PointPreprocess.from_transforms(FramePipeline(cfg, note_no_calib=False).transforms)
    with torch.no_grad():  # the export's own example frame (tools/export.py without --example)
        frame = preprocess(example_points(preprocess))
    model = convert(DetectorGraph(demo_model).eval(), frame, ops_library_path())
    again, _, report = quantize_detector(demo_model, model, frames)
    core = ov.Core()
    core.add_extension(ops_library_path())
    exported_report = json.loads((openvino_int8[0] / "rgd3d_model.json").read_text())["int8"]
    # Node names are numbered per process (OpenVINO counts the nodes it creates): all else is the same.
    assert _without_names(report) == _without_names(exported_report)
    assert len(report["float_convolutions"]) == len(exported_report["float_convolutions"])
    exported = core.compile_model(str(openvino_int8[0] / "detector.xml"), "CPU", {"INFERENCE_PRECISION_HINT": "f32"})
    ov.save_model(again, str(tmp_path / "again.xml"), compress_to_fp16=False)  # as the export writes it
    compiled = core.compile_model(str(tmp_path / "again.xml"), "CPU", {"INFERENCE_PRECISION_HINT": "f32"})
    for points in frames[:4]:
        assert all(np.array_equal(u, v) for u, v in zip(exported(points).values(), compiled(points).values()))


def test_bf16_is_the_cpus_choice_and_falls_back_to_fp32_with_a_note(openvino_fp32, frames_maps, tmp_path):
    from rgd3d_plugin.deploy import load

    folder = tmp_path / "bf16"
    shutil.copytree(openvino_fp32[0], folder)
    manifest = json.loads((folder / "rgd3d_model.json").read_text())
    (folder / "rgd3d_model.json").write_text(json.dumps(dict(manifest, precision="bf16")))
    runner = load(str(folder))
    if runner.inference_precision == "f32":
        assert runner.note.endswith("exported for bf16, but this CPU has no native bf16 (AMX or AVX512-BF16); "
                                    "running in f32")
        skip_machine_lacks("a CPU with native bf16 (the fallback to f32 was checked)")
    maps, names = frames_maps
    worst = _worst_errors(_dense(openvino_fp32[0]), _dense(openvino_fp32[0], "bf16"), maps, names)
    assert worst["heatmap"] <= HEATMAP_LOGIT_BOUND and worst["other"] <= MAP_BOUND, worst
    assert worst["heatmap"] > 0  # bf16 arithmetic really ran
