"""Shared inputs of the pillar baseline's tests (voxelization, PillarFeatureNet): its range, voxel size and
random points, some outside the range."""
import torch

PCR = [0.0, -2.0, -1.0, 4.0, 2.0, 1.0]
VOXEL = [0.5, 0.5, 2.0]


def random_points(n, seed=0):
    """[n, 5] points: x, y, z in a box wider than PCR, then two feature columns."""
    gen = torch.Generator().manual_seed(seed)
    xyz = torch.rand(n, 3, generator=gen) * torch.tensor([5.0, 5.0, 2.4]) - torch.tensor([0.5, 2.5, 1.2])
    return torch.cat([xyz, torch.randn(n, 2, generator=gen)], 1)  # some points outside PCR
