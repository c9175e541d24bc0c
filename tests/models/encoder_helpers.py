"""Shared inputs of the encoder tests: the authors' encoder configs and the real sample frames."""
import numpy as np
import torch

VOD_RANGE = [0.0, -25.6, -3.0, 51.2, 25.6, 2.0]
TJ4D_RANGE = [0.0, -39.68, -4.0, 69.12, 39.68, 2.0]
# Ref §3: per-column (mean, std) normalisation of the loader.
VOD_NORM = ([0, 0, 0, -12.339, -2.818, 0.037, 0], [1, 1, 1, 13.240, 1.926, 1.929, 1])
TJ4D_NORM = ([0, 0, 0, -6.569, 86.196, 10.526, -1.093, -0.347], [1, 1, 1, 1.496, 70.192, 3.643, 20.438, 3.902])


def authors_encoder_cfg(in_channels, pc_range, output_shape):
    """The authors' values (ref §9-§11), with the type name of this package."""
    return dict(type="PointGaussianEncoder", in_channels=in_channels, out_channels=64, pc_range=pc_range,
                output_shape=output_shape, lfa_cfg=dict(radius=0.32, reduce="mean"), gfa_cfg=True,
                gaussian_cfg=dict(max_offset=0.0, max_scale=1.0, pred_opacities=False))


def load_frame(path, dims, norm, pc_range):
    """Reads a .bin, normalises its columns and keeps the points strictly inside the range."""
    pts = np.fromfile(path, dtype=np.float32).reshape(-1, dims)
    pts = (pts - np.asarray(norm[0], np.float32)) / np.asarray(norm[1], np.float32)
    lo, hi = np.asarray(pc_range[:3]), np.asarray(pc_range[3:])
    keep = ((pts[:, :3] > lo) & (pts[:, :3] < hi)).all(1)
    return torch.from_numpy(pts[keep].copy())


def vod_frames(vod_example):
    paths = sorted((vod_example / "radar" / "training" / "velodyne").glob("*.bin"))
    return [load_frame(p, 7, VOD_NORM, VOD_RANGE) for p in paths]


def tj4d_frames(tj4d_sample, count=2):
    paths = sorted((tj4d_sample / "training" / "velodyne").glob("*.bin"))[:count]
    return [load_frame(p, 8, TJ4D_NORM, TJ4D_RANGE) for p in paths]


def random_frames(sizes, channels=7, extent=(6.0, 6.0, 1.0), seed=0, dtype=torch.float32):
    """Random frames with distinct heights, dense enough that radius-0.32 neighbourhoods are non-trivial."""
    gen = torch.Generator().manual_seed(seed)
    frames = []
    for n in sizes:
        xyz = torch.rand(n, 3, generator=gen, dtype=torch.float64) * torch.tensor(extent, dtype=torch.float64)
        xyz[:, 1] -= extent[1] / 2
        rest = torch.randn(n, channels - 3, generator=gen, dtype=torch.float64)
        frames.append(torch.cat([xyz, rest], 1).to(dtype))
    return frames
