"""CenterPoint training targets, vectorised over the objects of a batch (no per-object Python loop).

Semantics of mmdet3d's `CenterHead.get_targets_single` (ref §15): per task and frame, the task's objects
are ordered class by class (all of its first class in input order, then its second, ...) and the first
`max_objs` get slot k = their rank; the object's size in feature cells sets a Gaussian radius
max(min_radius, int(gaussian_radius)); the centre cell is the truncated (towards zero) continuous centre,
and objects whose cell is off the map are skipped (their slot stays empty); the Gaussians
(sigma = (2r + 1) / 6) are max-composed into the task's heatmap; the regression target is
[centre - cell (2), z_gravity, log dx, log dy, log dz (norm_bbox) or dims, sin yaw, cos yaw] and, for boxes
with velocity, [vx, vy].
"""
from typing import List, NamedTuple, Sequence

import torch

from rgd3d_plugin.models.layers import BOX_SIZE, BOX_SIZE_WITH_VELOCITY, box_code_size


class TaskTargets(NamedTuple):
    """Targets of one task for a batch of B frames.

    Attributes:
        heatmap: [B, num_class, H, W] Gaussian heatmap, peaks exactly 1.
        anno_box: [B, max_objs, 8] regression targets ([B, max_objs, 10] with velocity).
        ind: [B, max_objs] int64 flat index y * W + x of each object's centre cell.
        mask: [B, max_objs] bool, True for an assigned object.
        labels: [B, max_objs] int64 global class id of each slot (0 where unassigned).
    """
    heatmap: torch.Tensor
    anno_box: torch.Tensor
    ind: torch.Tensor
    mask: torch.Tensor
    labels: torch.Tensor


def gaussian_radius(height: torch.Tensor, width: torch.Tensor, min_overlap: float = 0.5) -> torch.Tensor:
    """CenterNet's radius, exactly as mmdet3d computes it (including its (b + sqrt(disc)) / 2 form of the
    three quadratic roots, without dividing by 2a).

    Args:
        height, width: [M] object size in feature cells.
        min_overlap: the IoU a box shifted by the radius must keep.

    Returns:
        [M] the smallest of the three roots.
    """
    b1 = height + width
    c1 = width * height * (1 - min_overlap) / (1 + min_overlap)
    r1 = (b1 + torch.sqrt(b1 ** 2 - 4 * c1)) / 2
    b2 = 2 * (height + width)
    c2 = (1 - min_overlap) * width * height
    r2 = (b2 + torch.sqrt(b2 ** 2 - 16 * c2)) / 2
    a3 = 4 * min_overlap
    b3 = -2 * min_overlap * (height + width)
    c3 = (min_overlap - 1) * width * height
    r3 = (b3 + torch.sqrt(b3 ** 2 - 4 * a3 * c3)) / 2
    return torch.minimum(torch.minimum(r1, r2), r3)


def draw_gaussians(heatmap: torch.Tensor, channel: torch.Tensor, cx: torch.Tensor, cy: torch.Tensor,
                   radius: torch.Tensor, max_radius: int) -> torch.Tensor:
    """Max-compose one Gaussian per object into `heatmap`, all objects at once.

    Args:
        heatmap: [K, H, W] maps (K = frames x classes), modified and returned.
        channel: [M] int64 index into K of each object.
        cx, cy: [M] int64 centre cells (inside the map).
        radius: [M] int64 radii, each <= max_radius.
        max_radius: window half-size shared by all objects (a Python int).

    Returns:
        `heatmap` with value max(old, exp(-(dx^2 + dy^2) / (2 sigma^2))) within |dx|, |dy| <= r.
    """
    num_maps, h, w = heatmap.shape
    offsets = torch.arange(-max_radius, max_radius + 1, device=heatmap.device)
    dy, dx = offsets.view(1, -1, 1), offsets.view(1, 1, -1)
    r = radius.view(-1, 1, 1)
    sigma = (2 * r + 1).to(heatmap.dtype) / 6
    value = torch.exp(-(dx * dx + dy * dy).to(heatmap.dtype) / (2 * sigma * sigma))
    x = cx.view(-1, 1, 1) + dx
    y = cy.view(-1, 1, 1) + dy
    valid = (dx.abs() <= r) & (dy.abs() <= r) & (x >= 0) & (x < w) & (y >= 0) & (y < h)
    flat = (channel.view(-1, 1, 1) * h + y) * w + x
    # Invalid window cells go to one spare slot past the end, so no boolean indexing (host sync) is needed.
    spare = num_maps * h * w
    flat = torch.where(valid, flat, torch.full_like(flat, spare))
    value = torch.where(valid, value, torch.zeros_like(value))
    buf = torch.cat([heatmap.reshape(-1), heatmap.new_zeros(1)])
    buf.scatter_reduce_(0, flat.reshape(-1), value.reshape(-1), reduce="amax", include_self=True)
    return buf[:spare].view(num_maps, h, w)


def rank_within_frame(batch_idx: torch.Tensor) -> torch.Tensor:
    """[M] position of each object among the objects of its frame, for a non-decreasing `batch_idx` [M]."""
    first = torch.searchsorted(batch_idx, batch_idx, right=False)
    return torch.arange(batch_idx.numel(), device=batch_idx.device) - first


def task_targets(boxes: torch.Tensor, labels: torch.Tensor, batch_idx: torch.Tensor, batch_size: int,
                 class_ids: Sequence[int], feature_size: Sequence[int], pc_range: Sequence[float],
                 voxel_size: Sequence[float], out_size_factor: int, gaussian_overlap: float, min_radius: int,
                 max_objs: int, norm_bbox: bool = True) -> TaskTargets:
    """Targets of one task.

    Args:
        boxes: [M, 7] GT boxes of the whole batch, (x, y, z_bottom, dx, dy, dz, yaw), sizes > 0, or [M, 9]
            with (vx, vy) appended: the regression code then ends with the velocity.
        labels: [M] int64 global class ids.
        batch_idx: [M] int64 frame of each box, non-decreasing.
        batch_size: number of frames B.
        class_ids: the global class ids of this task, in task order.
        feature_size: (W, H) of the heatmap in cells.
        pc_range: [x_min, y_min, ...] of the point cloud range.
        voxel_size: [vx, vy, ...] BEV pixel size in metres.
        out_size_factor: heatmap stride in BEV pixels.
        gaussian_overlap, min_radius, max_objs: CenterPoint target parameters.
        norm_bbox: regress log sizes.

    Returns:
        The task's TaskTargets.
    """
    w_map, h_map = int(feature_size[0]), int(feature_size[1])
    device, dtype = boxes.device, boxes.dtype
    num_class = len(class_ids)
    ids = torch.as_tensor(list(class_ids), device=device, dtype=torch.long)
    if boxes.shape[1] not in (BOX_SIZE, BOX_SIZE_WITH_VELOCITY):
        raise ValueError(f"boxes must have {BOX_SIZE} or {BOX_SIZE_WITH_VELOCITY} columns, got {tuple(boxes.shape)}")
    in_task = (labels.view(-1, 1) == ids.view(1, -1))
    local = in_task.long().argmax(dim=1)
    in_task = in_task.any(dim=1)
    # The task's boxes class by class, in input order within a class (a stable sort on frame, then class);
    # their rank within the frame is the target slot.
    order = torch.nonzero(in_task).view(-1)
    order = order[torch.argsort(batch_idx[order] * num_class + local[order], stable=True)]
    boxes, local, bidx = boxes[order], local[order], batch_idx[order]
    slot = rank_within_frame(bidx)
    cell_x = voxel_size[0] * out_size_factor
    cell_y = voxel_size[1] * out_size_factor
    width, length = boxes[:, 3] / cell_x, boxes[:, 4] / cell_y
    radius = gaussian_radius(length, width, gaussian_overlap).to(torch.long).clamp(min=min_radius)
    cx = (boxes[:, 0] - pc_range[0]) / cell_x
    cy = (boxes[:, 1] - pc_range[1]) / cell_y
    ix, iy = cx.to(torch.long), cy.to(torch.long)  # truncation towards zero, as mmdet3d's int32 cast
    keep = ((slot < max_objs) & (width > 0) & (length > 0)
            & (ix >= 0) & (ix < w_map) & (iy >= 0) & (iy < h_map))
    sel = torch.nonzero(keep).view(-1)
    boxes, local, bidx, slot = boxes[sel], local[sel], bidx[sel], slot[sel]
    radius, cx, cy, ix, iy = radius[sel], cx[sel], cy[sel], ix[sel], iy[sel]

    heatmap = boxes.new_zeros(batch_size * num_class, h_map, w_map)
    if sel.numel():
        max_radius = int(radius.max().clamp(max=max(h_map, w_map)))
        heatmap = draw_gaussians(heatmap, bidx * num_class + local, ix, iy, radius.clamp(max=max_radius),
                                 max_radius)
    heatmap = heatmap.view(batch_size, num_class, h_map, w_map)

    dims = boxes[:, 3:6].log() if norm_bbox else boxes[:, 3:6]
    z_gravity = boxes[:, 2] + boxes[:, 5] / 2
    parts = [torch.stack([cx - ix, cy - iy, z_gravity], dim=1), dims,
             torch.stack([boxes[:, 6].sin(), boxes[:, 6].cos()], dim=1), boxes[:, BOX_SIZE:]]
    code = torch.cat(parts, dim=1)
    anno_box = boxes.new_zeros(batch_size, max_objs, box_code_size(boxes.shape[1] == BOX_SIZE_WITH_VELOCITY))
    ind = torch.zeros(batch_size, max_objs, dtype=torch.long, device=device)
    mask = torch.zeros(batch_size, max_objs, dtype=torch.bool, device=device)
    slot_labels = torch.zeros(batch_size, max_objs, dtype=torch.long, device=device)
    anno_box[bidx, slot] = code.to(dtype)
    ind[bidx, slot] = iy * w_map + ix
    mask[bidx, slot] = True
    slot_labels[bidx, slot] = ids[local]
    return TaskTargets(heatmap, anno_box, ind, mask, slot_labels)


def centerpoint_targets(gt_boxes: List[torch.Tensor], gt_labels: List[torch.Tensor],
                        task_class_ids: Sequence[Sequence[int]], **cfg) -> List[TaskTargets]:
    """Targets of every task for a batch.

    Args:
        gt_boxes: per frame [M_i, 7] boxes (x, y, z_bottom, dx, dy, dz, yaw) with positive sizes, or [M_i, 9]
            with (vx, vy).
        gt_labels: per frame [M_i] int64 global class ids.
        task_class_ids: the global class ids of each task.
        **cfg: the keyword arguments of :func:`task_targets` after `class_ids`.

    Returns:
        One TaskTargets per task.
    """
    boxes = torch.cat(gt_boxes, dim=0)
    labels = torch.cat(gt_labels, dim=0)
    counts = torch.tensor([b.shape[0] for b in gt_boxes], device=boxes.device)
    batch_idx = torch.repeat_interleave(torch.arange(len(gt_boxes), device=boxes.device), counts)
    return [task_targets(boxes, labels, batch_idx, len(gt_boxes), ids, **cfg) for ids in task_class_ids]
