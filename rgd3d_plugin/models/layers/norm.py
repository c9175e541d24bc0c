"""Normalisation layers from mmcv-style `norm_cfg` dicts, without mmcv."""
from types import MappingProxyType
from typing import Mapping, Optional

from torch import nn

# Accepted types and the feature dimensionality each one fixes (None: the layer's own).
NORM_TYPES = {"BN": None, "BN1d": 1, "BN2d": 2, "SyncBN": None}
# mmdet3d's default of SECOND and SECONDFPN (ref §13: the authors' value too).
BEV_NORM_CFG = MappingProxyType(dict(type="BN", eps=1e-3, momentum=0.01))
_NORM_KEYS = ("eps", "momentum", "affine", "track_running_stats", "requires_grad")


def build_norm_layer(norm_cfg: Optional[Mapping], num_features: int, dim: int) -> nn.Module:
    """A batch normalisation from `dict(type, eps, momentum, affine, track_running_stats, requires_grad)`.

    'BN' and 'SyncBN' normalise the features the layer has (`dim`); 'BN1d' and 'BN2d' insist on theirs, so a
    1D config in a 2D place fails here instead of at the first forward. 'SyncBN' is torch's SyncBatchNorm,
    which is a plain batch norm outside a distributed run. Unset `eps` is 1e-5, as in mmcv.

    Args:
        norm_cfg: the config, or None for no normalisation.
        num_features: channels C.
        dim: 1 for [N, C] / [N, C, L] features, 2 for [B, C, H, W] maps.

    Returns:
        nn.BatchNorm1d, nn.BatchNorm2d, nn.SyncBatchNorm, or nn.Identity for None.

    Raises:
        ValueError: an unknown type or key, or a type of the other dimensionality, naming it.
    """
    if norm_cfg is None:
        return nn.Identity()
    if not isinstance(norm_cfg, Mapping):
        raise TypeError(f"norm_cfg must be a dict or None, got {type(norm_cfg).__name__}")
    cfg = dict(norm_cfg)
    norm_type = cfg.pop("type", None)
    if norm_type not in NORM_TYPES:
        raise ValueError(f"norm_cfg type must be one of {tuple(NORM_TYPES)}, got {norm_type!r}")
    fixed = NORM_TYPES[norm_type]
    if fixed is not None and fixed != dim:
        raise ValueError(f"norm_cfg type {norm_type!r} normalises {fixed}D features, but this layer normalises "
                         f"{dim}D ones: use 'BN' or 'BN{dim}d'")
    unknown = sorted(set(cfg) - set(_NORM_KEYS))
    if unknown:
        raise ValueError(f"norm_cfg has unknown keys {unknown} (accepted: {list(_NORM_KEYS)})")
    requires_grad = cfg.pop("requires_grad", True)
    if norm_type == "SyncBN":
        layer = nn.SyncBatchNorm(num_features, **cfg)
    else:
        layer = (nn.BatchNorm1d if dim == 1 else nn.BatchNorm2d)(num_features, **cfg)
    for param in layer.parameters():
        param.requires_grad_(requires_grad)
    return layer
