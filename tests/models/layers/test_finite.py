"""clamp_finite: NaN -> 0, +-inf -> +-bound, the rest clamped into [-bound, bound], with a finite gradient."""
import torch

from rgd3d_plugin.models.layers import clamp_finite

NAN, INF = float("nan"), float("inf")


def test_values():
    x = torch.tensor([NAN, INF, -INF, 5.0, -0.5, 2.0, -2.0])
    assert clamp_finite(x, 2.0).tolist() == [0.0, 2.0, -2.0, 2.0, -0.5, 2.0, -2.0]


def test_the_gradient_is_finite_and_passes_only_inside_the_bound():
    x = torch.tensor([NAN, INF, 5.0, -0.5, 1.5], requires_grad=True)
    clamp_finite(x, 2.0).sum().backward()
    assert x.grad.tolist() == [0.0, 0.0, 0.0, 1.0, 1.0]
