"""Which CPU code path of the compiled splat runs: compiled per capability by setup.py, chosen at run time."""
import platform

import pytest
import torch

from rgd3d_plugin.ops import bev_gaussian_splat, build_info
from tests.no_skip import machine_has, skip_machine_lacks
from tests.ops.cpu_capabilities import cpu_flags, runnable_capabilities, splat_workload


def test_build_info_reports_the_compiled_and_the_selected_path(monkeypatch):
    monkeypatch.delenv("RGD3D_CPU_CAPABILITY", raising=False)
    info = build_info()
    x86 = platform.machine().lower() in ("x86_64", "amd64")
    assert info["cpu_capabilities"] == (["default", "avx2"] if x86 else ["default"])
    flags = cpu_flags()
    if x86 and not flags:
        skip_machine_lacks("/proc/cpuinfo to compare with")
    assert info["cpu_capability"] == ("avx2" if x86 and {"avx2", "fma"} <= flags else "default")


def test_environment_variable_caps_the_path(monkeypatch):
    best = runnable_capabilities()[-1]
    monkeypatch.setenv("RGD3D_CPU_CAPABILITY", "default")
    assert build_info()["cpu_capability"] == "default"
    monkeypatch.setenv("RGD3D_CPU_CAPABILITY", "avx2")  # a cap, not a demand: never more than the CPU has
    assert build_info()["cpu_capability"] == best


def test_unknown_capability_is_refused_by_name(monkeypatch):
    monkeypatch.setenv("RGD3D_CPU_CAPABILITY", "avx512")
    with pytest.raises(ValueError, match=r"RGD3D_CPU_CAPABILITY must be 'default' or 'avx2', got 'avx512'"):
        build_info()
    with pytest.raises(ValueError, match=r"RGD3D_CPU_CAPABILITY"):
        bev_gaussian_splat(torch.zeros(1, 3), torch.ones(1, 3), torch.tensor([[1.0, 0, 0, 0]]), torch.ones(1),
                           torch.ones(1, 1), torch.zeros(1, dtype=torch.long), 1, (0, 0, 1, 1), (2, 2), backend="cpu")


@machine_has("avx2" in runnable_capabilities(), "a CPU with AVX2 and FMA (or this build has no AVX2 path)")
def test_default_and_avx2_paths_agree(monkeypatch):
    # FMA contraction rounds differently, so the two agree to float32 rounding, not bit for bit.
    results = {}
    for capability in ("default", "avx2"):
        monkeypatch.setenv("RGD3D_CPU_CAPABILITY", capability)
        assert build_info()["cpu_capability"] == capability
        out, grads = splat_workload(2)
        results[capability] = [out.detach(), *grads]
    for got, want in zip(results["avx2"], results["default"]):
        assert not torch.equal(got, torch.zeros_like(got))
        torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-5 * float(want.abs().max()))
