"""tools/benchmark.py --precision bf16 --exported --conv-profile: eager fp32, eager bf16 and the package timed in
one run, with their convolutions' time and rate."""
import json

import pytest

from tests.deploy.helpers import DEMO_CONFIG, run_tool


@pytest.mark.slow
def test_benchmark_times_eager_precisions_and_the_package_in_one_run(demo_dir, demo_checkpoint, demo_package):
    from rgd3d_plugin.precision import bf16_supported

    data = demo_dir / "data" / "synthetic_vod"
    out = run_tool("benchmark.py", DEMO_CONFIG, demo_checkpoint, "--samples", 3, "--warmup", 1, "--stage-samples", 2,
                   "--precision", "bf16", "--exported", demo_package[0], "--conv-profile", "--json",
                   "--cfg-options", f"test_dataloader.dataset.data_root={data}")
    result = json.loads(out.strip().splitlines()[-1])
    precision = "bf16" if bf16_supported("cpu") else "fp32"
    assert result["precision"] == precision and result["samples"] == 3
    modes = result["modes"]
    want = {"eager fp32", "exported fp32"} | ({"eager bf16"} if precision == "bf16" else set())
    assert set(modes) == want
    for name, mode in modes.items():
        assert mode["ms_per_frame"] > 0
        eager_ms = modes["eager fp32"]["ms_per_frame"]
        assert mode["speedup_vs_eager_fp32"] == pytest.approx(eager_ms / mode["ms_per_frame"])
    assert modes["exported fp32"]["speedup_vs_eager_same_precision"] == modes["exported fp32"]["speedup_vs_eager_fp32"]
    assert "exported fp32" in out and "vs eager fp32" in out
    # Every mode computes the same convolutions (the demo's 128 x 128 BEV grid); the package's are profiled too.
    gflop = {mode["conv_gflop"] for mode in modes.values()}
    assert len(gflop) == 1 and gflop.pop() > 0.1
    for name, mode in modes.items():
        assert mode["conv_ms"] > 0 and 0 < mode["conv_share"] <= 1, name
        assert mode["conv_gflops_per_s"] == pytest.approx(mode["conv_gflop"] / (mode["conv_ms"] / 1e3)), name
    assert "GFLOP at" in out
