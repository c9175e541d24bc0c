"""BatchNorm2d from its definition, and batch norms with non-trivial statistics, for the float64 oracles of
the backbone and neck tests.

The oracle's constants are ref §13's, not read from the modules: a layer built with another eps or momentum
fails the comparison.
"""
import torch
from torch import nn

BN_EPS, BN_MOMENTUM = 1e-3, 0.01


def randomise_batch_norms(module, gen):
    """Non-trivial affine parameters and running statistics, so that each of them shows in the output."""
    with torch.no_grad():
        for bn in module.modules():
            if isinstance(bn, nn.BatchNorm2d):
                c = bn.num_features
                bn.weight.copy_(torch.rand(c, generator=gen, dtype=torch.float64) + 0.5)
                bn.bias.copy_(torch.randn(c, generator=gen, dtype=torch.float64) * 0.2)
                bn.running_mean.copy_(torch.randn(c, generator=gen, dtype=torch.float64) * 0.2)
                bn.running_var.copy_(torch.rand(c, generator=gen, dtype=torch.float64) + 0.5)
    return module


def batch_norm(x, bn, training, eps=BN_EPS):
    """BatchNorm2d from its definition: [B, C, H, W] normalised by the batch's (training) or the running
    statistics, then scaled and shifted; in training also the running statistics the step leaves behind
    (momentum-weighted, the variance unbiased). Returns (y, (running_mean, running_var))."""
    shape = (1, -1, 1, 1)
    if training:
        mean = x.mean(dim=(0, 2, 3))
        var = ((x - mean.view(shape)) ** 2).mean(dim=(0, 2, 3))
        n = x.numel() // x.shape[1]
        running = ((1 - BN_MOMENTUM) * bn.running_mean + BN_MOMENTUM * mean,
                   (1 - BN_MOMENTUM) * bn.running_var + BN_MOMENTUM * var * n / (n - 1))
    else:
        mean, var, running = bn.running_mean, bn.running_var, (bn.running_mean, bn.running_var)
    y = (x - mean.view(shape)) / torch.sqrt(var.view(shape) + eps) * bn.weight.view(shape) + bn.bias.view(shape)
    return y, running
