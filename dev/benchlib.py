"""What the dev benchmarks share: the splat benchmark frames, their Gaussians, the machine's name.

Imported by the scripts beside it (`python dev/<script>.py` puts dev/ on the path). Needs only torch, so
the GPU check runs where mmengine is missing. How they time (`fastest`, `median_cuda_seconds`) is
`rgd3d_plugin.profiling.timing`, which tools/benchmark.py uses too.
"""
import os
import platform
from typing import List, Sequence, Tuple

import torch

# name, bev_range (xmin, ymin, xmax, ymax), (H, W), Gaussians per frame: VoD-sized (0.16 m pixels) and TJ4D-sized.
SPLAT_FRAMES: Sequence[Tuple[str, Tuple[float, float, float, float], Tuple[int, int], int]] = (
    ("VoD", (0.0, -25.6, 51.2, 25.6), (320, 320), 300),
    ("VoD", (0.0, -25.6, 51.2, 25.6), (320, 320), 1500),
    ("TJ4D", (0.0, -39.68, 69.12, 39.68), (496, 432), 1000),
)
CHANNELS = 64


def make_gaussians(bev_range, per_frame: int, batch_size: int, channels: int = CHANNELS, seed: int = 0,
                   device="cpu") -> List[torch.Tensor]:
    """Radar-like Gaussians for `bev_gaussian_splat`: uniform over the map, z in [-3, 2] m, standard
    deviations 0.1 to 0.6 m, random (unnormalised) quaternions, opacities 0.2 to 1, normal features.

    Returns:
        [means [N, 3], scales [N, 3], rotations [N, 4], opacities [N], features [N, C], batch_idx [N]],
        N = per_frame * batch_size, frame b holding Gaussians b * per_frame ... (b + 1) * per_frame - 1.
    """
    gen = torch.Generator().manual_seed(seed)
    n = per_frame * batch_size
    lo = torch.tensor([bev_range[0], bev_range[1], -3.0])
    hi = torch.tensor([bev_range[2], bev_range[3], 2.0])
    tensors = [lo + (hi - lo) * torch.rand(n, 3, generator=gen), 0.1 + 0.5 * torch.rand(n, 3, generator=gen),
               torch.randn(n, 4, generator=gen), 0.2 + 0.8 * torch.rand(n, generator=gen),
               torch.randn(n, channels, generator=gen), torch.arange(batch_size).repeat_interleave(per_frame)]
    return [t.to(device) for t in tensors]


def machine() -> str:
    """The CPU model (as `lscpu | grep 'Model name'`) and the core count."""
    model = platform.processor() or platform.machine()
    if os.path.isfile("/proc/cpuinfo"):
        with open("/proc/cpuinfo") as f:
            model = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), model)
    return f"{model}, {os.cpu_count()} cores"
