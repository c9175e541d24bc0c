"""CenterPoint detection head for radar boxes (x, y, z, dx, dy, dz, yaw[, vx, vy]), with the Box Gaussian Loss."""
import logging
from types import MappingProxyType
from typing import Dict, List, Mapping, Optional, Sequence, Tuple, Union

import torch
from mmengine.logging import print_log
from mmengine.model import BaseModule, ModuleList
from mmengine.structures import InstanceData

from rgd3d_plugin.models.layers import (
    BOX_CODE_SIZE,
    BOX_SIZE,
    REGRESSION_HEADS,
    VELOCITY_HEAD,
    ConvModule,
    box_code_size,
    box_size,
    clamp_finite,
)
from rgd3d_plugin.registry import MODELS, TASK_UTILS, build_nested
from rgd3d_plugin.structures.boxes import wrap_angle

from .centerpoint_targets import TaskTargets, centerpoint_targets
from .head_cfg import check_test_cfg, check_train_cfg
from .nms import circle_nms, rotated_nms
from .separate_head import DEFAULT_CONV_CFG, DEFAULT_NORM_CFG

# Raw outputs are clamped to this before the losses, so a diverging prediction gives large, finite losses.
_MAX_LOGIT = 1.0e4
_MAX_LOG_SIZE = 6.9  # exp(6.9) ~ 1 km
_CLIP = 1e-4  # mmdet3d's clip_sigmoid bounds (ref §16)
# Channels of each regression branch, in code order.
_HEAD_CHANNELS = dict(reg=2, height=1, dim=3, rot=2, vel=2)
_BEV_COLUMNS = [0, 1, 3, 4, 6]  # (x, y, dx, dy, yaw) of a decoded box, for the rotated NMS

DEFAULT_COMMON_HEADS = MappingProxyType(dict(reg=(2, 2), height=(1, 2), dim=(3, 2), rot=(2, 2)))
DEFAULT_LOSS_CLS = MappingProxyType(dict(type="GaussianFocalLoss", reduction="mean"))
DEFAULT_LOSS_BBOX = MappingProxyType(dict(type="L1Loss", reduction="mean", loss_weight=0.25))
DEFAULT_SEPARATE_HEAD = MappingProxyType(dict(type="SeparateHead", init_bias=-2.19, final_kernel=3))


def _gather_cells(x: torch.Tensor, ind: torch.Tensor) -> torch.Tensor:
    """[B, D, H, W] maps at flat cell indices [B, M] -> [B, M, D]."""
    b, d = x.shape[:2]
    return x.reshape(b, d, -1).gather(2, ind.unsqueeze(1).expand(-1, d, -1)).transpose(1, 2)


@MODELS.register_module()
class CenterHead(BaseModule):
    """Shared 3x3 ConvModule, then one SeparateHead per task (ref §14), CenterPoint targets and losses
    (ref §15-§18), top-K decoding and circle or rotated NMS (ref §19).

    Module names and state-dict keys are mmdet3d 1.x's (`shared_conv.conv.weight`, `shared_conv.bn.*`,
    `task_heads.0.reg.0.conv.weight`, `task_heads.0.reg.1.weight`, ...), so mmdet3d checkpoints load strictly.
    Nested parts (bbox_coder, separate_head, losses) are built in this plugin's scope: `SeparateHead`,
    `mmdet.GaussianFocalLoss` or `mmdet3d.CenterPointBBoxCoder` are this plugin's, whatever is installed, with
    a logged note for a scoped name (`rgd3d_plugin/integration/scopes.py`, which says how to turn it off).

    Args:
        in_channels: input channels (an int, or a list that is summed).
        tasks: [dict(num_class, class_names)]; global class ids follow the concatenated class names.
        bbox_coder: config of a TASK_UTILS coder (CenterPointBBoxCoder); its code_size is 9 with a `vel`
            branch, else 7.
        common_heads: dict(name=(out_channels, num_conv)) of the regression branches: reg (2), height (1),
            dim (3), rot (2), and optionally vel (2) for boxes with velocity.
        loss_cls: heatmap loss config (GaussianFocalLoss).
        loss_bbox: regression loss config (L1Loss, loss_weight 0.25).
        loss_gaussian: optional Box Gaussian Loss config.
        separate_head: SeparateHead config (type, init_bias, final_kernel, head_conv, ...).
        share_conv_channel: channels of the shared conv.
        num_heatmap_convs: convs of the heatmap branch.
        conv_cfg: conv config of the shared conv (`dict(type='Conv2d')`).
        norm_cfg: batch-norm config of the shared conv (default BN2d: eps 1e-5, momentum 0.1).
        bias: bias of the shared conv: 'auto' (none before a norm) or a bool.
        norm_bbox: regress log sizes.
        bgl_xy_in_cells: compute the BGL centre offsets in heatmap cells instead of metres, the authors'
            unit mismatch (ref §18); only the configs that reproduce the paper set it.
        train_cfg: mmdet3d's `train_cfg.pts`: grid_size, voxel_size, out_size_factor, point_cloud_range,
            gaussian_overlap, min_radius, max_objs, dense_reg, code_weights (see head_cfg.check_train_cfg).
        test_cfg: mmdet3d's `test_cfg.pts`: nms_type, min_radius, post_max_size, score_threshold,
            post_center_limit_range, pre_max_size, nms_thr (see head_cfg.check_test_cfg).
        init_cfg: mmengine init config.
    """

    def __init__(self, in_channels: Union[int, Sequence[int]] = 256, tasks: Optional[List[dict]] = None,
                 bbox_coder: Optional[dict] = None, common_heads: Mapping = DEFAULT_COMMON_HEADS,
                 loss_cls: Mapping = DEFAULT_LOSS_CLS, loss_bbox: Mapping = DEFAULT_LOSS_BBOX,
                 loss_gaussian: Optional[dict] = None, separate_head: Mapping = DEFAULT_SEPARATE_HEAD,
                 share_conv_channel: int = 64, num_heatmap_convs: int = 2,
                 conv_cfg: Optional[Mapping] = DEFAULT_CONV_CFG, norm_cfg: Optional[Mapping] = DEFAULT_NORM_CFG,
                 bias: Union[bool, str] = "auto", norm_bbox: bool = True, bgl_xy_in_cells: bool = False,
                 train_cfg: Optional[Mapping] = None, test_cfg: Optional[Mapping] = None,
                 init_cfg: Union[dict, list, None] = None) -> None:
        super().__init__(init_cfg=init_cfg)
        if not tasks:
            raise ValueError("tasks must list at least one dict(num_class=..., class_names=[...])")
        common_heads = dict(common_heads)
        missing = [k for k in REGRESSION_HEADS if k not in common_heads]
        if missing:
            raise ValueError(f"common_heads must define {list(REGRESSION_HEADS)}; missing {missing}")
        for name, branch in common_heads.items():
            if name not in _HEAD_CHANNELS:
                raise ValueError(f"common_heads: unknown branch {name!r}; CenterHead regresses "
                                 f"{list(_HEAD_CHANNELS)}")
            if branch[0] != _HEAD_CHANNELS[name]:
                raise ValueError(f"common_heads[{name!r}] must have {_HEAD_CHANNELS[name]} channels, got {branch[0]}")
        if bbox_coder is None:
            raise ValueError("bbox_coder is required (e.g. dict(type='CenterPointBBoxCoder', ...))")
        self.with_velocity = VELOCITY_HEAD in common_heads
        self.reg_heads = REGRESSION_HEADS + ((VELOCITY_HEAD,) if self.with_velocity else ())
        self.code_size = box_code_size(self.with_velocity)
        in_channels = in_channels if isinstance(in_channels, int) else sum(in_channels)
        self.in_channels = in_channels
        self.class_names = [name for task in tasks for name in task["class_names"]]
        self.task_class_ids, start = [], 0
        for i, task in enumerate(tasks):
            if task["num_class"] != len(task["class_names"]):
                raise ValueError(f"tasks[{i}]: num_class {task['num_class']} != len(class_names) "
                                 f"{len(task['class_names'])}")
            self.task_class_ids.append(list(range(start, start + task["num_class"])))
            start += task["num_class"]
        self.norm_bbox = norm_bbox
        self.bgl_xy_in_cells = bgl_xy_in_cells

        self.bbox_coder = build_nested(TASK_UTILS, dict(bbox_coder), key="bbox_coder")
        if self.bbox_coder.code_size != box_size(self.with_velocity):
            raise ValueError(f"bbox_coder.code_size = {self.bbox_coder.code_size} needs "
                             f"{'no ' if self.bbox_coder.code_size == BOX_SIZE else 'a '}'{VELOCITY_HEAD}' branch "
                             f"in common_heads (it has {list(common_heads)})")
        self.train_cfg = None if train_cfg is None else check_train_cfg(train_cfg, self.code_size, self.bbox_coder)
        self.test_cfg = None if test_cfg is None else check_test_cfg(test_cfg, len(tasks), self.bbox_coder)
        self.loss_cls = build_nested(MODELS, dict(loss_cls), key="loss_cls")
        self.loss_bbox = build_nested(MODELS, dict(loss_bbox), key="loss_bbox")
        self.loss_gaussian = build_nested(MODELS, dict(loss_gaussian), key="loss_gaussian") if loss_gaussian else None
        if self.loss_gaussian is not None and self.loss_gaussian.per_class \
                and len(self.loss_gaussian.a) != len(self.class_names):
            raise ValueError(f"loss_gaussian.a has {len(self.loss_gaussian.a)} values but the tasks name "
                             f"{len(self.class_names)} classes {self.class_names}")

        self.shared_conv = ConvModule(in_channels, share_conv_channel, 3, padding=1, bias=bias, conv_cfg=conv_cfg,
                                      norm_cfg=norm_cfg)
        heads = []
        for ids in self.task_class_ids:
            branch_cfg = dict(common_heads, heatmap=(len(ids), num_heatmap_convs))
            heads.append(build_nested(MODELS, dict(separate_head, in_channels=share_conv_channel,
                                                   heads=branch_cfg), key="separate_head"))
        self.task_heads = ModuleList(heads)  # mmengine's: forwards init_weights to each SeparateHead

    def forward(self, x: Union[torch.Tensor, Sequence[torch.Tensor]]) -> List[Dict[str, torch.Tensor]]:
        """Args: x: [B, in_channels, H, W] (or a one-element list of it). Returns per task
        {reg [B,2,H,W], height [B,1,H,W], dim [B,3,H,W], rot [B,2,H,W], (vel [B,2,H,W],)
        heatmap [B,num_class,H,W]}."""
        if isinstance(x, (list, tuple)):
            if len(x) != 1:
                raise ValueError(f"x must be one feature map (or a one-element list of it), got {len(x)} levels")
            x = x[0]
        if x.dim() != 4 or x.shape[1] != self.in_channels:
            raise ValueError(f"x must have shape [B, {self.in_channels}, H, W], got {tuple(x.shape)}")
        x = self.shared_conv(x)
        return [head(x) for head in self.task_heads]

    # ------------------------------------------------------------------ training
    def loss(self, x: torch.Tensor, batch_data_samples: list) -> Dict[str, torch.Tensor]:
        """Forward and losses; `batch_data_samples` carry `gt_instances_3d` (bboxes_3d, labels_3d)."""
        return self.loss_by_feat(self(x), [s.gt_instances_3d for s in batch_data_samples])

    def _clean_gt(self, batch_gt_instances_3d: list, device: torch.device):
        """Per frame boxes [M, 7] (or [M, 9] with velocity) and labels [M]; degenerate boxes dropped."""
        width = box_size(self.with_velocity)
        boxes, labels = [], []
        for i, inst in enumerate(batch_gt_instances_3d):
            b, lab = inst.bboxes_3d, inst.labels_3d
            b = getattr(b, "tensor", b)  # mmdet3d's box objects (bottom-centre boxes) carry a tensor
            accepted = (width,) if self.with_velocity else (BOX_SIZE, BOX_SIZE + 2)
            if not isinstance(b, torch.Tensor) or b.dim() != 2 or b.shape[1] not in accepted:
                want = " or ".join(f"[M, {w}]" for w in accepted)
                raise ValueError(f"batch_gt_instances_3d[{i}].bboxes_3d must be a Tensor (or a box object) "
                                 f"{want}, got {getattr(b, 'shape', type(b))}")
            if not isinstance(lab, torch.Tensor) or lab.shape != b.shape[:1]:
                raise ValueError(f"batch_gt_instances_3d[{i}].labels_3d must be a Tensor [{b.shape[0]}], got "
                                 f"{getattr(lab, 'shape', type(lab))}")
            boxes.append(b[:, :width].to(device=device, dtype=torch.float32))
            labels.append(lab.to(device=device, dtype=torch.long))
        # Velocities may be NaN (unknown): the regression loss masks them; the box itself must be finite.
        good = [(torch.isfinite(b[:, :BOX_SIZE]).all(dim=1) & (b[:, 3:6] > 0).all(dim=1)) for b in boxes]
        num_bad = int(sum((~g).sum() for g in good)) if good else 0  # one host sync per batch
        if num_bad:
            print_log(f"CenterHead: skipped {num_bad} ground-truth box(es) with a non-positive or non-finite "
                      f"size or position; fix them in the annotations or filter them in the pipeline",
                      logger="current", level=logging.WARNING)
            boxes = [b[g] for b, g in zip(boxes, good)]
            labels = [lab[g] for lab, g in zip(labels, good)]
        return boxes, labels

    def get_targets(self, batch_gt_instances_3d: list, device: torch.device) -> List[TaskTargets]:
        """One TaskTargets per task for the batch (see centerpoint_targets)."""
        if self.train_cfg is None:
            raise ValueError("CenterHead needs train_cfg (grid_size, voxel_size, ...) to compute losses")
        cfg = self.train_cfg
        boxes, labels = self._clean_gt(batch_gt_instances_3d, device)
        osf = cfg.out_size_factor
        feature_size = [cfg.grid_size[0] // osf, cfg.grid_size[1] // osf]
        return centerpoint_targets(
            boxes, labels, self.task_class_ids, feature_size=feature_size, pc_range=cfg.point_cloud_range,
            voxel_size=cfg.voxel_size, out_size_factor=osf, gaussian_overlap=cfg.gaussian_overlap,
            min_radius=cfg.min_radius, max_objs=cfg.max_objs * cfg.dense_reg, norm_bbox=self.norm_bbox)

    def loss_by_feat(self, preds: List[Dict[str, torch.Tensor]],
                     batch_gt_instances_3d: list) -> Dict[str, torch.Tensor]:
        """Per task `task{i}.loss_heatmap`, `task{i}.loss_bbox` and (with BGL) `task{i}.loss_gaussian`."""
        targets = self.get_targets(batch_gt_instances_3d, preds[0]["heatmap"].device)
        code_weights = preds[0]["heatmap"].new_tensor(self.train_cfg.code_weights)
        losses = {}
        for t, (pred, tgt) in enumerate(zip(preds, targets)):
            if pred["heatmap"].shape != tgt.heatmap.shape:
                raise ValueError(f"task {t}: heatmap prediction {tuple(pred['heatmap'].shape)} does not match the "
                                 f"target {tuple(tgt.heatmap.shape)} from train_cfg.grid_size / out_size_factor")
            heat = clamp_finite(pred["heatmap"], _MAX_LOGIT).sigmoid().clamp(_CLIP, 1 - _CLIP)
            num_peaks = tgt.heatmap.eq(1).sum().to(heat.dtype)
            losses[f"task{t}.loss_heatmap"] = self.loss_cls(heat, tgt.heatmap, avg_factor=num_peaks.clamp(min=1))

            code = clamp_finite(torch.cat([pred[k] for k in self.reg_heads], dim=1), _MAX_LOGIT)
            code = _gather_cells(code, tgt.ind)  # [B, max_objs, code_size]
            mask = tgt.mask.to(code.dtype)
            num_pos = mask.sum()
            weight = mask.unsqueeze(-1) * (~torch.isnan(tgt.anno_box)).to(code.dtype) * code_weights
            losses[f"task{t}.loss_bbox"] = self.loss_bbox(code, tgt.anno_box, weight, avg_factor=num_pos + 1e-4)
            if self.loss_gaussian is not None:
                losses[f"task{t}.loss_gaussian"] = self._box_gaussian_loss(code, tgt, num_pos)
        return losses

    def _box_gaussian_loss(self, code: torch.Tensor, tgt: TaskTargets, num_pos: torch.Tensor) -> torch.Tensor:
        """BGL on the boxes decoded at the GT centre cells, averaged over the positives (ref §17, §18)."""
        mask = tgt.mask.reshape(-1)
        code = code.reshape(-1, self.code_size)[:, :BOX_CODE_SIZE]
        target = tgt.anno_box.reshape(-1, self.code_size)[:, :BOX_CODE_SIZE]
        delta = code[:, :3] - target[:, :3]
        if not self.bgl_xy_in_cells:
            cfg = self.train_cfg
            cell = delta.new_tensor([cfg.voxel_size[0] * cfg.out_size_factor,
                                     cfg.voxel_size[1] * cfg.out_size_factor, 1.0])
            delta = delta * cell
        if self.norm_bbox:
            pred_sizes = code[:, 3:6].clamp(max=_MAX_LOG_SIZE).exp()
            target_sizes = target[:, 3:6].exp()
        else:
            pred_sizes, target_sizes = code[:, 3:6], target[:, 3:6]
        # Unassigned slots hold zeros: give them a unit target box so that no 1/0 appears; weight 0 drops them.
        target_sizes = torch.where(mask.unsqueeze(-1), target_sizes, torch.ones_like(target_sizes))
        rot = code[:, 6:8] / code[:, 6:8].norm(dim=1, keepdim=True).clamp(min=1e-6)
        return self.loss_gaussian.forward_parts(
            delta, pred_sizes, rot[:, 0], rot[:, 1], target_sizes, target[:, 6], target[:, 7],
            labels=tgt.labels.reshape(-1), weight=mask.to(code.dtype), avg_factor=num_pos.clamp(min=1))

    # ------------------------------------------------------------------ inference
    def predict(self, x: torch.Tensor, batch_data_samples: list) -> List[InstanceData]:
        """Forward and decoding; returns one InstanceData per frame."""
        return self.predict_by_feat(self(x), [s.metainfo for s in batch_data_samples])

    def _task_keep(self, t: int, dec: Dict[str, torch.Tensor]) -> torch.Tensor:
        """[B, K] kept candidates of task t: test_cfg's filters and NMS in mmdet3d's order."""
        cfg = self.test_cfg
        valid = dec["mask"]
        if cfg.score_threshold > 0:
            valid = valid & (dec["scores"] >= cfg.score_threshold)
        if cfg.pre_max_size is not None:
            valid = valid & (valid.cumsum(dim=1) <= cfg.pre_max_size)  # rows are sorted by score
        if cfg.nms_type == "circle":
            keep = circle_nms(dec["bboxes"][..., :2], valid, cfg.min_radius[t], cfg.post_max_size)
        else:
            keep = rotated_nms(dec["bboxes"][..., _BEV_COLUMNS], valid, cfg.nms_thr, cfg.post_max_size)
        if cfg.post_center_limit_range is not None:
            centre = dec["bboxes"][..., :3]
            lo = centre.new_tensor(cfg.post_center_limit_range[:3])
            hi = centre.new_tensor(cfg.post_center_limit_range[3:])
            keep = keep & ((centre >= lo) & (centre <= hi)).all(dim=-1)
        return keep

    def predict_by_feat(self, preds: List[Dict[str, torch.Tensor]],
                        batch_input_metas: Optional[list] = None) -> List[InstanceData]:
        """Decode every task, filter and NMS per task (test_cfg), and merge.

        Args:
            preds: the forward's per-task maps.
            batch_input_metas: per-frame metainfo; a frame whose metainfo has mmdet3d's `box_type_3d` gets
                its boxes as `box_type_3d(boxes, box_dim)`, else as a tensor.

        Returns:
            Per frame InstanceData with bboxes_3d [K, 7] (z at the box bottom, yaw in [-pi, pi); [K, 9] with
            velocity), scores_3d [K], labels_3d [K] int64 global class ids.
        """
        boxes, scores, labels, keep = self.decode_by_feat(preds)
        results = []
        for b in range(boxes.shape[0]):
            k = keep[b]
            frame_boxes = boxes[b][k]
            box_type = (batch_input_metas[b] or {}).get("box_type_3d") if batch_input_metas else None
            if box_type is not None:
                frame_boxes = box_type(frame_boxes, frame_boxes.shape[-1])
            results.append(InstanceData(bboxes_3d=frame_boxes, scores_3d=scores[b][k], labels_3d=labels[b][k]))
        return results

    def decode_by_feat(self, preds: List[Dict[str, torch.Tensor]]) -> Tuple[torch.Tensor, ...]:
        """`predict_by_feat` before the per-frame selection, as plain tensors (what torch.export can trace).

        Returns:
            boxes [B, M, 7] (z at the box bottom, yaw in [-pi, pi); [B, M, 9] with velocity), scores [B, M],
            labels [B, M] int64 global class ids and keep [B, M] bool (the candidates of every task that pass
            the filters and the NMS).
        """
        if self.test_cfg is None:
            raise ValueError("CenterHead needs test_cfg (min_radius, post_max_size) to predict")
        boxes, scores, labels, keeps = [], [], [], []
        for t, pred in enumerate(preds):
            dim = pred["dim"].clamp(max=_MAX_LOG_SIZE).exp() if self.norm_bbox else pred["dim"]
            dec = self.bbox_coder.decode(pred["heatmap"].sigmoid(), pred["rot"][:, 0:1], pred["rot"][:, 1:2],
                                         pred["height"], dim, pred["reg"], vel=pred.get(VELOCITY_HEAD))
            keeps.append(self._task_keep(t, dec))
            boxes.append(dec["bboxes"])
            scores.append(dec["scores"])
            labels.append(dec["labels"] + self.task_class_ids[t][0])
        boxes, scores, labels, keep = (torch.cat(v, dim=1) for v in (boxes, scores, labels, keeps))
        # Gravity centre -> bottom, yaw -> [-pi, pi).
        boxes = torch.cat([boxes[..., :2], boxes[..., 2:3] - boxes[..., 5:6] / 2, boxes[..., 3:6],
                           wrap_angle(boxes[..., 6:7]), boxes[..., BOX_SIZE:]], dim=-1)
        return boxes, scores, labels, keep
