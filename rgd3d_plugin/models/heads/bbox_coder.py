"""CenterPoint box coder: decode the per-task head maps into top-K scored boxes."""
from typing import Dict, Optional, Sequence

import torch

from rgd3d_plugin.models.layers import BOX_SIZE, BOX_SIZE_WITH_VELOCITY
from rgd3d_plugin.registry import TASK_UTILS


@TASK_UTILS.register_module()
class CenterPointBBoxCoder:
    """Decode CenterPoint maps to boxes (x, y, z_gravity, dx, dy, dz, yaw[, vx, vy]) (ref §19).

    Args:
        pc_range: [x_min, y_min] (longer lists allowed) of the point cloud range.
        out_size_factor: heatmap stride in BEV pixels.
        voxel_size: [vx, vy] BEV pixel size in metres.
        post_center_range: [x_min, y_min, z_min, x_max, y_max, z_max] range of kept centres, or None.
        max_num: K, the top-K candidates per task and frame (over all its classes and cells).
        score_threshold: keep scores strictly above this; None or 0 keep all.
        code_size: 7 (no velocity) or 9 (with vx, vy: the head then needs a `vel` branch); mmdet3d's
            default is 9.
    """

    def __init__(self, pc_range: Sequence[float], out_size_factor: int, voxel_size: Sequence[float],
                 post_center_range: Optional[Sequence[float]] = None, max_num: int = 100,
                 score_threshold: Optional[float] = None, code_size: int = BOX_SIZE_WITH_VELOCITY) -> None:
        if code_size not in (BOX_SIZE, BOX_SIZE_WITH_VELOCITY):
            raise ValueError(f"code_size must be {BOX_SIZE} (x, y, z, dx, dy, dz, yaw) or {BOX_SIZE_WITH_VELOCITY} "
                             f"(and vx, vy), got {code_size}")
        if post_center_range is not None and len(post_center_range) != 6:
            raise ValueError(f"post_center_range must have 6 values, got {len(post_center_range)}")
        if len(pc_range) < 2 or len(voxel_size) < 2:
            raise ValueError(f"pc_range and voxel_size need at least (x, y), got {list(pc_range)} and "
                             f"{list(voxel_size)}")
        if not isinstance(max_num, int) or max_num < 1:
            raise ValueError(f"max_num must be a positive int, got {max_num!r}")
        self.pc_range = list(pc_range)
        self.out_size_factor = out_size_factor
        self.voxel_size = list(voxel_size)
        self.post_center_range = None if post_center_range is None else list(post_center_range)
        self.max_num = max_num
        self.score_threshold = score_threshold
        self.code_size = code_size

    @property
    def with_velocity(self) -> bool:
        """Whether the decoded boxes carry (vx, vy)."""
        return self.code_size == BOX_SIZE_WITH_VELOCITY

    def decode(self, heat: torch.Tensor, rot_sine: torch.Tensor, rot_cosine: torch.Tensor, hei: torch.Tensor,
               dim: torch.Tensor, reg: torch.Tensor, vel: Optional[torch.Tensor] = None) -> Dict[str, torch.Tensor]:
        """Top-K decoding, batched.

        Args:
            heat: [B, C, H, W] heatmap scores (after the sigmoid).
            rot_sine, rot_cosine: [B, 1, H, W] raw yaw sine / cosine outputs.
            hei: [B, 1, H, W] gravity-centre z in metres.
            dim: [B, 3, H, W] sizes (already exp-ed where norm_bbox).
            reg: [B, 2, H, W] sub-cell centre offsets.
            vel: [B, 2, H, W] velocities; required with code_size 9, refused with 7.

        Returns:
            dict with `bboxes` [B, K, code_size] (z at the gravity centre), `scores` [B, K] (descending),
            `labels` [B, K] int64 task-local class, `mask` [B, K] bool (score and range filters).
        """
        if (vel is not None) != self.with_velocity:
            raise ValueError(f"code_size {self.code_size} {'needs' if self.with_velocity else 'takes no'} vel maps")
        b, c, h, w = heat.shape
        k = min(self.max_num, c * h * w)
        scores, flat = heat.reshape(b, -1).topk(k, dim=1)
        labels = torch.div(flat, h * w, rounding_mode="floor")
        cell = flat % (h * w)
        ys = torch.div(cell, w, rounding_mode="floor").to(heat.dtype)
        xs = (cell % w).to(heat.dtype)

        def gather(m: torch.Tensor) -> torch.Tensor:  # [B, D, H, W] -> [B, K, D]
            return m.reshape(b, m.shape[1], h * w).gather(2, cell.unsqueeze(1).expand(-1, m.shape[1], -1)) \
                .transpose(1, 2)

        offset = gather(reg)
        xs = (xs + offset[..., 0]) * self.out_size_factor * self.voxel_size[0] + self.pc_range[0]
        ys = (ys + offset[..., 1]) * self.out_size_factor * self.voxel_size[1] + self.pc_range[1]
        yaw = torch.atan2(gather(rot_sine), gather(rot_cosine))
        parts = [xs.unsqueeze(-1), ys.unsqueeze(-1), gather(hei), gather(dim), yaw]
        if vel is not None:
            parts.append(gather(vel))
        boxes = torch.cat(parts, dim=-1)
        mask = torch.ones_like(scores, dtype=torch.bool)
        if self.score_threshold:  # mmdet3d skips the filter for 0 as for None
            mask &= scores > self.score_threshold
        if self.post_center_range is not None:
            lo = boxes.new_tensor(self.post_center_range[:3])
            hi = boxes.new_tensor(self.post_center_range[3:])
            mask &= ((boxes[..., :3] >= lo) & (boxes[..., :3] <= hi)).all(dim=-1)
        return dict(bboxes=boxes, scores=scores, labels=labels, mask=mask)
