"""The detector's convolutional part, as one module: BEV map -> backbone -> neck -> projection -> head maps.

This is the interface the exporters and the precision conversions use (`RadarGaussianDet3D.dense_network`,
`set_dense_network`), instead of reaching into the detector's attributes by name: the AOTInductor package
folds the projection into the head, the bf16 conversion changes the dtype of these parts, and the OpenVINO
int8 export calibrates exactly this network.
"""
from typing import Dict, List, Optional

import torch
from torch import nn


def dense_features(backbone: nn.Module, neck: Optional[nn.Module], bev_proj: Optional[nn.Module],
                   bev: torch.Tensor) -> torch.Tensor:
    """backbone, the neck's first output, the projection: BEV map [B, C, H, W] -> the head's input."""
    x = backbone(bev)
    if neck is not None:
        x = neck(x)
    if isinstance(x, (list, tuple)):
        x = x[0]
    return bev_proj(x) if bev_proj is not None else x


class DenseNetwork(nn.Module):
    """BEV map [B, C, H, W] -> the head's maps (per task a dict of [B, c, H', W'] maps: heatmap, reg, height, dim,
    rot, vel).

    Args:
        backbone, neck, bev_proj, head: the detector's parts (shared, not copied); neck and bev_proj may be None.
    """

    def __init__(self, backbone: nn.Module, neck: Optional[nn.Module], bev_proj: Optional[nn.Module],
                 head: nn.Module) -> None:
        super().__init__()
        self.backbone, self.neck, self.bev_proj, self.head = backbone, neck, bev_proj, head

    @property
    def conv_parts(self) -> List[nn.Module]:
        """The parts that exist, in the order the map flows through them: the first takes the BEV map, the last
        returns the maps that are decoded."""
        return [part for part in (self.backbone, self.neck, self.bev_proj, self.head) if part is not None]

    def replace(self, **parts: Optional[nn.Module]) -> "DenseNetwork":
        """A network over the same parts but those given (backbone, neck, bev_proj, head)."""
        unknown = sorted(set(parts) - {"backbone", "neck", "bev_proj", "head"})
        if unknown:
            raise ValueError(f"DenseNetwork has no part(s) {unknown}")
        current = dict(backbone=self.backbone, neck=self.neck, bev_proj=self.bev_proj, head=self.head)
        return DenseNetwork(**dict(current, **parts))

    def features(self, bev: torch.Tensor) -> torch.Tensor:
        """BEV map [B, C, H, W] -> the head's input [B, C_head, H', W']."""
        return dense_features(self.backbone, self.neck, self.bev_proj, bev)

    def forward(self, bev: torch.Tensor) -> List[Dict[str, torch.Tensor]]:
        return self.head(self.features(bev))
