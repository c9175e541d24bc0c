"""The exported detector: one frame's preprocessed points -> (boxes, scores, labels), as a torch module.

`DetectorGraph` goes through the detector's export interface: its data preprocessor (voxelisation for pillar
models), `bev_map` (encoder and scatter), a dense network (`dense_network()`, or a rewritten copy of it) and
`decode` (the head's decoding with circle NMS), then keeps the selected candidates. It is traceable by
`torch.export` with a dynamic number of points (at least one: a frame that the preprocessing leaves empty has
no detections and never reaches the graph); the compiled ops enter through their fake kernels.
"""
from typing import Optional, Tuple

import torch
from torch import nn


class DetectorGraph(nn.Module):
    """points [M >= 1, C] (after the test pipeline) -> boxes [K, 7], scores [K], labels [K] int64.

    Args:
        detector: a RadarGaussianDet3D in eval mode (data_preprocessor, bev_map, dense_network, decode), in fp32
            or after `rgd3d_plugin.precision.to_bf16_convolutions`.
        dense: the network from the BEV map to the head's maps (default: the detector's `dense_network()`).
    """

    def __init__(self, detector: nn.Module, dense: Optional[nn.Module] = None) -> None:
        super().__init__()
        self.detector = detector
        self.dense = detector.dense_network() if dense is None else dense

    def forward(self, points: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Boxes (x, y, z_bottom, dx, dy, dz, yaw) in the radar frame with yaw in [-pi, pi), their scores
        (descending within each task) and labels (global class ids)."""
        inputs = self.detector.data_preprocessor(dict(inputs=dict(points=[points])), False)["inputs"]
        if "voxels" in inputs:
            # Range-filtered points fill at least one pillar; the trace needs to know it (BatchNorm of the
            # pillar features branches on emptiness). A voxel grid smaller than the range fails here.
            torch._check(inputs["voxels"]["voxels"].numel() != 0)
        boxes, scores, labels, keep = self.detector.decode(self.dense(self.detector.bev_map(inputs)))
        return boxes[0][keep[0]], scores[0][keep[0]], labels[0][keep[0]]
