"""torch.compile(fullgraph=True) of RGD3D's tensor-mode forward (points -> head outputs) on CPU:
no graph break at the custom ops (radius_neighbors, bev_gaussian_splat), dynamic point counts, eager results."""

import pytest
import torch
import torch._dynamo

from tests import REPO_ROOT
from tests.models.det_helpers import small_config_model

CONFIGS = REPO_ROOT / "configs"
PC_RANGE = [0, -5.12, -3, 10.24, 5.12, 2]


def _frame(n, seed):
    gen = torch.Generator().manual_seed(seed)
    xyz = torch.rand(n, 3, generator=gen) * torch.tensor([10.0, 10.0, 4.0]) + torch.tensor([0.1, -5.0, -2.9])
    return torch.cat([xyz, torch.randn(n, 4, generator=gen)], 1)


@pytest.mark.slow
def test_tensor_forward_compiles_as_one_graph_with_dynamic_point_counts():
    model = small_config_model(CONFIGS / "_base_" / "models" / "rgd3d_vod.py", PC_RANGE, [0.16, 0.16, 5],
                               [64, 64, 1]).eval()
    # radius_neighbors' pair count depends on the data: dynamo must trace it, not break on it. (config.patch,
    # not monkeypatch: monkeypatch's undo deletes the key, which hides it from torch.export for the session.)
    torch._dynamo.reset()
    compiled = torch.compile(lambda x: model(x, mode="tensor"), fullgraph=True, dynamic=True)
    with torch.no_grad(), torch._dynamo.config.patch(capture_dynamic_output_shape_ops=True):
        for n, seed in ((150, 0), (230, 1)):
            inputs = dict(points=[_frame(n, seed), _frame(n // 2, seed + 10)])
            got, want = compiled(inputs), model(inputs, mode="tensor")
            flat_got, flat_want = torch.utils._pytree.tree_leaves(got), torch.utils._pytree.tree_leaves(want)
            assert len(flat_got) == len(flat_want) > 0
            for g, w in zip(flat_got, flat_want):
                torch.testing.assert_close(g, w, rtol=1e-4, atol=1e-4)
