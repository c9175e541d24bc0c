"""The accuracy route of docs/inference.md: tools/infer.py's KITTI files scored by tools/eval_kitti.py give, in
fp32, exactly the demo's tools/test.py metrics; in bf16, every class's 3D AP within 0.5 of fp32."""
import json

import pytest

from tests.deploy.helpers import DEMO_CONFIG, run_tool
from tests.no_skip import skip_machine_lacks

CLASSES = ("Car", "Pedestrian", "Cyclist")


def _ap(demo_dir, checkpoint, precision, out_dir):
    data = demo_dir / "data" / "synthetic_vod" / "radar_5_scans"
    split = data / "ImageSets" / "val.txt"
    frames = [data / "training" / "velodyne_reduced" / f"{frame}.bin" for frame in split.read_text().split()]
    run_tool("infer.py", DEMO_CONFIG, checkpoint, *frames, "--calib", data / "training" / "calib", "--precision",
             precision, "--out-dir", out_dir)
    run_tool("eval_kitti.py", "--protocol", "vod", data / "training" / "label_2", out_dir / "kitti",
             "--vod-devkit-1-0-3", "--frame-ids", split, "--json", out_dir / "ap.json")
    return json.loads((out_dir / "ap.json").read_text())


@pytest.mark.slow
def test_fp32_reproduces_the_test_tool_and_bf16_stays_within_half_a_point(demo_dir, demo_checkpoint, tmp_path):
    from rgd3d_plugin.precision import bf16_supported

    metrics = json.loads((demo_dir / "metrics.json").read_text())
    fp32 = _ap(demo_dir, demo_checkpoint, "fp32", tmp_path / "fp32")
    for region in ("entire_area", "roi"):
        for cls in CLASSES:
            for kind in ("3d", "bev"):
                assert fp32[region][f"{cls}_{kind}"] == pytest.approx(metrics[f"vod/{region}/{cls}_{kind}"],
                                                                      abs=1e-9), (region, cls, kind)
    if not bf16_supported("cpu"):
        skip_machine_lacks("a CPU with native bf16 (the fp32 half of the test passed)")
    bf16 = _ap(demo_dir, demo_checkpoint, "bf16", tmp_path / "bf16")
    for region in ("entire_area", "roi"):
        for cls in CLASSES:
            assert abs(bf16[region][f"{cls}_3d"] - fp32[region][f"{cls}_3d"]) <= 0.5, (region, cls)
