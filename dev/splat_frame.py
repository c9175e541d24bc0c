"""Splats one radar frame into a BEV picture with rgd3d_plugin.ops.bev_gaussian_splat.

Each radar point becomes a Gaussian at the point (isotropic, `--sigma` metres, opacity 0.9) whose 3 features
are an RGB colour from its RCS, so the PNG shows the op itself: occlusion-aware compositing, higher points on top.

    python dev/splat_frame.py [--frame ../shared/data/vod_example/radar/training/velodyne/00549.bin]
                              [--out docs/images/splat_vod_00549.png]

Without a frame file it splats a random cloud. The grid is VoD's: x in [0, 51.2] m, y in [-25.6, 25.6] m,
0.16 m pixels (320 x 320).
"""
import argparse
import os
import pathlib

import numpy as np
import torch

from rgd3d_plugin.ops import bev_gaussian_splat
from rgd3d_plugin.runtime.shared_data import shared_data_dir

REPO = pathlib.Path(__file__).resolve().parents[1]

VOD_RANGE = (0.0, -25.6, 51.2, 25.6)
VOD_SHAPE = (320, 320)
VOD_POINT_DIMS = 7  # x, y, z, RCS, v_r, v_r_compensated, time


def load_points(path: str) -> np.ndarray:
    """A VoD radar .bin file as [N, 7] float32; raises ValueError naming the file when its size is wrong."""
    raw = np.fromfile(path, dtype=np.float32)
    if raw.size % VOD_POINT_DIMS:
        raise ValueError(f"{path}: {raw.size} float32 values is not a multiple of {VOD_POINT_DIMS} (VoD radar layout)")
    return raw.reshape(-1, VOD_POINT_DIMS)


def random_points(n: int = 300, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pts = np.zeros((n, VOD_POINT_DIMS), dtype=np.float32)
    pts[:, 0] = rng.uniform(0, 51.2, n)
    pts[:, 1] = rng.uniform(-25.6, 25.6, n)
    pts[:, 2] = rng.uniform(-2, 2, n)
    pts[:, 3] = rng.normal(-14, 10, n)
    return pts


def splat_points(points: np.ndarray, sigma: float = 0.35) -> torch.Tensor:
    """[N, >=4] radar points -> [H, W, 3] RGB BEV image in [0, 1] (colour = RCS, composited top-down)."""
    import matplotlib

    xyz = torch.from_numpy(points[:, :3].copy())
    rcs = np.clip((points[:, 3] + 30.0) / 40.0, 0.0, 1.0)  # about -30 to +10 dBsm
    colours = torch.from_numpy(matplotlib.colormaps["plasma"](rcs)[:, :3].astype(np.float32))
    n = len(points)
    rotations = torch.zeros(n, 4)
    rotations[:, 0] = 1.0
    image = bev_gaussian_splat(xyz, torch.full((n, 3), sigma), rotations, torch.full((n,), 0.9), colours,
                               torch.zeros(n, dtype=torch.long), 1, VOD_RANGE, VOD_SHAPE)
    return image[0].permute(1, 2, 0).clamp(0, 1)


def save_png(points: np.ndarray, image: torch.Tensor, out_path: str, title: str) -> None:
    """Points (left) and their splat (right), x forward (up), y to the left, as seen from above."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    extent = (VOD_RANGE[1], VOD_RANGE[3], VOD_RANGE[0], VOD_RANGE[2])
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.8), dpi=110)
    axes[0].scatter(points[:, 1], points[:, 0], s=3, c=points[:, 3], cmap="plasma", vmin=-30, vmax=10)
    axes[0].set(xlim=(extent[1], extent[0]), ylim=(extent[2], extent[3]), aspect="equal", facecolor="black",
                title=f"{len(points)} radar points", xlabel="y (m)", ylabel="x (m)")
    # Row = y, column = x in the op's output; show x up and y to the left.
    axes[1].imshow(np.flipud(image.numpy().transpose(1, 0, 2))[:, ::-1], extent=(extent[1], extent[0], extent[2],
                                                                                  extent[3]))
    axes[1].set(title="bev_gaussian_splat (colour = RCS)", xlabel="y (m)")
    fig.suptitle(title)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(out_path)), exist_ok=True)
    fig.savefig(out_path)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    default_frame = str(shared_data_dir(REPO) / "vod_example" / "radar" / "training" / "velodyne" / "00549.bin")
    parser.add_argument("--frame", default=default_frame, help="VoD radar .bin (a random cloud if it is absent)")
    parser.add_argument("--out", default="docs/images/splat_vod_00549.png")
    parser.add_argument("--sigma", type=float, default=0.35, help="Gaussian standard deviation in metres")
    args = parser.parse_args()
    if os.path.isfile(args.frame):
        points, title = load_points(args.frame), f"VoD radar frame {os.path.basename(args.frame)[:-4]}"
    else:
        points, title = random_points(), "random radar-like cloud (no VoD frame found)"
    image = splat_points(points, args.sigma)
    save_png(points, image, args.out, title)
    print(f"{title}: {len(points)} points splatted to {tuple(image.shape[:2])} -> {args.out}")


if __name__ == "__main__":
    main()
