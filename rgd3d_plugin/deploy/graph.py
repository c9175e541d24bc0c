"""The exported detector: one frame's preprocessed points -> (boxes, scores, labels), as a torch module.

`DetectorGraph` chains the detector's data preprocessor (voxelisation for pillar models), `extract_feat`, the
head's forward and its decoding with circle NMS (`decode_by_feat`), then keeps the selected candidates. It is
traceable by `torch.export` with a dynamic number of points (at least one: a frame that the preprocessing
leaves empty has no detections and never reaches the graph); the compiled ops enter through their fake kernels.
"""
from typing import Tuple

import torch
from torch import nn


class DetectorGraph(nn.Module):
    """points [M >= 1, C] (after the test pipeline) -> boxes [K, 7], scores [K], labels [K] int64.

    Args:
        detector: a RadarGaussianDet3D in eval mode (data_preprocessor, extract_feat, pts_bbox_head with
            forward and decode_by_feat), in fp32 or after `rgd3d_plugin.precision.to_bf16_convolutions`.
    """

    def __init__(self, detector: nn.Module) -> None:
        super().__init__()
        self.detector = detector

    def forward(self, points: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Boxes (x, y, z_bottom, dx, dy, dz, yaw) in the radar frame with yaw in [-pi, pi), their scores
        (descending within each task) and labels (global class ids)."""
        head = self.detector.pts_bbox_head
        inputs = self.detector.data_preprocessor(dict(inputs=dict(points=[points])), False)["inputs"]
        if "voxels" in inputs:
            # Range-filtered points fill at least one pillar; the trace needs to know it (BatchNorm of the
            # pillar features branches on emptiness). A voxel grid smaller than the range fails here.
            torch._check(inputs["voxels"]["voxels"].numel() != 0)
        maps = head(self.detector.extract_feat(inputs))
        boxes, scores, labels, keep = head.decode_by_feat(maps)
        return boxes[0][keep[0]], scores[0][keep[0]], labels[0][keep[0]]
