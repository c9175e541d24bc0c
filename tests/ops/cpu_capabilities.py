"""The CPU code paths of the compiled splat that this machine can run, and a workload to run on them."""
import pathlib
import platform

import torch

from rgd3d_plugin.ops import bev_gaussian_splat, build_info


def cpu_flags() -> set:
    """The instruction-set flags of this CPU from /proc/cpuinfo (empty where there is none)."""
    path = pathlib.Path("/proc/cpuinfo")
    if not path.is_file():
        return set()
    for line in path.read_text().splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def runnable_capabilities() -> list:
    """'default', plus 'avx2' where it is compiled and the CPU has AVX2 and FMA."""
    compiled = build_info()["cpu_capabilities"]
    has_avx2 = platform.machine().lower() in ("x86_64", "amd64") and {"avx2", "fma"} <= cpu_flags()
    return ["default"] + (["avx2"] if "avx2" in compiled and has_avx2 else [])


def splat_workload(threads):
    """600 Gaussians in 3 frames on a 100 x 100 map through the CPU backend: (out, gradients of 5 inputs)."""
    gen = torch.Generator().manual_seed(5)
    n, channels = 600, 16
    means = torch.rand(n, 3, generator=gen) * torch.tensor([30.0, 30.0, 3.0]) - torch.tensor([0, 15.0, 1.5])
    leaves = [means, 0.1 + torch.rand(n, 3, generator=gen), torch.randn(n, 4, generator=gen),
              0.1 + 0.9 * torch.rand(n, generator=gen), torch.randn(n, channels, generator=gen)]
    leaves = [t.requires_grad_() for t in leaves]
    batch_idx = torch.randint(0, 3, (n,), generator=gen)
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        out = bev_gaussian_splat(*leaves, batch_idx, 3, (0.0, -16.0, 32.0, 16.0), (100, 100), backend="cpu")
        grads = torch.autograd.grad((out * torch.randn(out.shape, generator=gen)).sum(), leaves)
    finally:
        torch.set_num_threads(previous)
    return out, grads
