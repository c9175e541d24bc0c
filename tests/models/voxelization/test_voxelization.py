"""Hard voxelization against a loop transcribed from mmcv's definition."""

import numpy as np
import pytest
import torch

from rgd3d_plugin.models.voxelization import Voxelization
from tests.models.pillar_helpers import PCR, VOXEL, random_points


def voxelize_loop(points, voxel_size, pcr, max_points, max_voxels):
    """mmcv's sequential hard voxelization, point by point, in float32 as its kernel."""
    grid = [round((pcr[a + 3] - pcr[a]) / voxel_size[a]) for a in range(3)]
    index, voxels, coors = {}, [], []
    for p in points.numpy():
        c = [int(np.floor((np.float32(p[a]) - np.float32(pcr[a])) / np.float32(voxel_size[a]))) for a in range(3)]
        if any(c[a] < 0 or c[a] >= grid[a] for a in range(3)):
            continue
        key = (c[2], c[1], c[0])
        if key not in index:
            if len(voxels) >= max_voxels:
                continue
            index[key] = len(voxels)
            voxels.append([])
            coors.append(key)
        if len(voxels[index[key]]) < max_points:
            voxels[index[key]].append(p)
    dense = np.zeros((len(voxels), max_points, points.shape[1]), np.float32)
    for v, pts in enumerate(voxels):
        dense[v, :len(pts)] = pts
    return dense, np.array(coors, np.int32).reshape(-1, 3), np.array([len(v) for v in voxels], np.int32)


@pytest.mark.parametrize("max_points, max_voxels", [(3, 1000), (2, 7), (64, 64)])
def test_voxelization_equals_mmcv_loop(max_points, max_voxels):
    points = random_points(300)
    layer = Voxelization(VOXEL, PCR, max_points, max_voxels)
    voxels, coors, num = layer(points)
    want = voxelize_loop(points, VOXEL, PCR, max_points, max_voxels)
    assert coors.dtype == num.dtype == torch.int32
    np.testing.assert_array_equal(voxels.numpy(), want[0])
    np.testing.assert_array_equal(coors.numpy(), want[1])
    np.testing.assert_array_equal(num.numpy(), want[2])


def test_voxelization_train_test_caps_and_empty():
    layer = Voxelization(VOXEL, PCR, 4, (5, 9))
    points = random_points(200, seed=1)
    assert layer.train()(points)[0].shape[0] == 5
    assert layer.eval()(points)[0].shape[0] == 9
    assert layer.grid_size == [8, 8, 1]
    voxels, coors, num = layer(torch.zeros(0, 5))
    assert voxels.shape == (0, 4, 5) and coors.shape == (0, 3) and num.shape == (0,)
    with pytest.raises(ValueError, match="max_num_points must be a positive int"):
        Voxelization(VOXEL, PCR, -1, 100)
    with pytest.raises(ValueError, match="max_voxels must be a positive int or a"):
        Voxelization(VOXEL, PCR, 4, (1, 2, 3))
    with pytest.raises(ValueError, match=r"points must be a Tensor \[N, C >= 3\]"):
        layer(torch.zeros(5, 2))
