"""CenterPoint detection head for radar boxes (x, y, z, dx, dy, dz, yaw), with the Box Gaussian Loss."""
import logging
from typing import Dict, List, Optional, Sequence, Tuple, Union

import torch
from mmengine.logging import print_log
from mmengine.model import BaseModule, ModuleList
from mmengine.structures import InstanceData
from rgd3d_plugin.registry import MODELS, TASK_UTILS
from rgd3d_plugin.structures.boxes import wrap_angle

from .centerpoint_targets import TaskTargets, centerpoint_targets
from .circle_nms import circle_nms
from .conv_module import ConvBNReLU

# Raw outputs are clamped to this before the losses, so a diverging prediction gives large, finite losses.
_MAX_LOGIT = 1.0e4
_MAX_LOG_SIZE = 6.9  # exp(6.9) ~ 1 km
_CLIP = 1e-4  # clip_sigmoid bounds (spec 5.3)
_REG_KEYS = ("reg", "height", "dim", "rot")


def _finite(x: torch.Tensor, bound: float = _MAX_LOGIT) -> torch.Tensor:
    return torch.nan_to_num(x, nan=0.0, posinf=bound, neginf=-bound).clamp(-bound, bound)


def _gather_cells(x: torch.Tensor, ind: torch.Tensor) -> torch.Tensor:
    """[B, D, H, W] maps at flat cell indices [B, M] -> [B, M, D]."""
    b, d = x.shape[:2]
    return x.reshape(b, d, -1).gather(2, ind.unsqueeze(1).expand(-1, d, -1)).transpose(1, 2)


@MODELS.register_module()
class CenterHead(BaseModule):
    """Shared 3x3 conv, then one SeparateHead per task (spec 5.1), CenterPoint targets and losses (5.2-5.4),
    top-K decoding and circle NMS (5.5).

    Args:
        in_channels: input channels (an int, or a list that is summed).
        tasks: [dict(num_class, class_names)]; global class ids follow the concatenated class names.
        bbox_coder: config of a TASK_UTILS coder (CenterPointBBoxCoder).
        common_heads: dict(name=(out_channels, num_conv)) of the regression branches; must hold reg (2),
            height (1), dim (3) and rot (2).
        loss_cls: heatmap loss config (GaussianFocalLoss).
        loss_bbox: regression loss config (L1Loss, loss_weight 0.25).
        loss_gaussian: optional Box Gaussian Loss config.
        separate_head: SeparateHead config (type, init_bias, final_kernel, head_conv).
        share_conv_channel: channels of the shared conv.
        num_heatmap_convs: convs of the heatmap branch.
        norm_cfg: BN config of the shared conv (mmcv default eps 1e-5, momentum 0.1).
        norm_bbox: regress log sizes.
        bgl_xy_in_cells: compute the BGL centre offsets in heatmap cells instead of metres, the authors'
            unit mismatch (spec 5.3 / 5.4, quirk 8); only the configs that reproduce the paper set it.
        train_cfg: grid_size, voxel_size, out_size_factor, point_cloud_range, gaussian_overlap, min_radius,
            max_objs, code_weights (mmdet3d's `train_cfg.pts`).
        test_cfg: min_radius (per task, squared metres), post_max_size, nms_type='circle' (`test_cfg.pts`).
        init_cfg: mmengine init config.
    """

    def __init__(self, in_channels: Union[int, Sequence[int]] = 256, tasks: Optional[List[dict]] = None,
                 bbox_coder: Optional[dict] = None, common_heads: Optional[dict] = None,
                 loss_cls: Optional[dict] = None, loss_bbox: Optional[dict] = None,
                 loss_gaussian: Optional[dict] = None, separate_head: Optional[dict] = None,
                 share_conv_channel: int = 64, num_heatmap_convs: int = 2, norm_cfg: Optional[dict] = None,
                 norm_bbox: bool = True, bgl_xy_in_cells: bool = False, train_cfg: Optional[dict] = None,
                 test_cfg: Optional[dict] = None, init_cfg: Union[dict, list, None] = None) -> None:
        super().__init__(init_cfg=init_cfg)
        if not tasks:
            raise ValueError("tasks must list at least one dict(num_class=..., class_names=[...])")
        common_heads = dict(common_heads or dict(reg=(2, 2), height=(1, 2), dim=(3, 2), rot=(2, 2)))
        missing = [k for k in _REG_KEYS if k not in common_heads]
        if missing:
            raise ValueError(f"common_heads must define {list(_REG_KEYS)}; missing {missing}")
        if bbox_coder is None:
            raise ValueError("bbox_coder is required (e.g. dict(type='CenterPointBBoxCoder', ...))")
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
        self.train_cfg = train_cfg
        self.test_cfg = test_cfg
        if test_cfg is not None:
            self._check_test_cfg(test_cfg)

        self.bbox_coder = TASK_UTILS.build(bbox_coder)
        self.loss_cls = MODELS.build(loss_cls or dict(type="GaussianFocalLoss", reduction="mean"))
        self.loss_bbox = MODELS.build(loss_bbox or dict(type="L1Loss", reduction="mean", loss_weight=0.25))
        self.loss_gaussian = MODELS.build(loss_gaussian) if loss_gaussian else None
        if self.loss_gaussian is not None and self.loss_gaussian.per_class \
                and len(self.loss_gaussian.a) != len(self.class_names):
            raise ValueError(f"loss_gaussian.a has {len(self.loss_gaussian.a)} values but the tasks name "
                             f"{len(self.class_names)} classes {self.class_names}")
        if train_cfg is not None and len(train_cfg.get("code_weights", [1.0] * 8)) != 8:
            raise ValueError(f"train_cfg.code_weights needs 8 values (dx, dy, z, log dims, sin, cos), got "
                             f"{list(train_cfg['code_weights'])}")

        self.shared_conv = ConvBNReLU(in_channels, share_conv_channel, 3, norm_cfg)
        separate_head = dict(separate_head or dict(type="SeparateHead", init_bias=-2.19, final_kernel=3))
        heads = []
        for ids in self.task_class_ids:
            branch_cfg = dict(common_heads, heatmap=(len(ids), num_heatmap_convs))
            heads.append(MODELS.build(dict(separate_head, in_channels=share_conv_channel, heads=branch_cfg)))
        self.task_heads = ModuleList(heads)  # mmengine's: forwards init_weights to each SeparateHead

    def _check_test_cfg(self, cfg: dict) -> None:
        if cfg.get("nms_type", "circle") != "circle":
            raise ValueError(f"test_cfg.nms_type must be 'circle', got {cfg['nms_type']!r}")
        if len(cfg["min_radius"]) != len(self.task_class_ids):
            raise ValueError(f"test_cfg.min_radius needs one value per task ({len(self.task_class_ids)}), got "
                             f"{list(cfg['min_radius'])}")

    def forward(self, x: Union[torch.Tensor, Sequence[torch.Tensor]]) -> List[Dict[str, torch.Tensor]]:
        """Args: x: [B, in_channels, H, W] (or a one-element list of it). Returns per task
        {reg [B,2,H,W], height [B,1,H,W], dim [B,3,H,W], rot [B,2,H,W], heatmap [B,num_class,H,W]}."""
        if isinstance(x, (list, tuple)):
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
        boxes, labels = [], []
        for i, inst in enumerate(batch_gt_instances_3d):
            b, lab = inst.bboxes_3d, inst.labels_3d
            if not isinstance(b, torch.Tensor) or b.dim() != 2 or b.shape[1] != 7:
                raise ValueError(f"batch_gt_instances_3d[{i}].bboxes_3d must be a Tensor [M, 7], got "
                                 f"{getattr(b, 'shape', type(b))}")
            if not isinstance(lab, torch.Tensor) or lab.shape != b.shape[:1]:
                raise ValueError(f"batch_gt_instances_3d[{i}].labels_3d must be a Tensor [{b.shape[0]}], got "
                                 f"{getattr(lab, 'shape', type(lab))}")
            boxes.append(b.to(device=device, dtype=torch.float32))
            labels.append(lab.to(device=device, dtype=torch.long))
        good = [(torch.isfinite(b).all(dim=1) & (b[:, 3:6] > 0).all(dim=1)) for b in boxes]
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
        osf = cfg["out_size_factor"]
        feature_size = [cfg["grid_size"][0] // osf, cfg["grid_size"][1] // osf]
        return centerpoint_targets(
            boxes, labels, self.task_class_ids, feature_size=feature_size, pc_range=cfg["point_cloud_range"],
            voxel_size=cfg["voxel_size"], out_size_factor=osf, gaussian_overlap=cfg["gaussian_overlap"],
            min_radius=cfg["min_radius"], max_objs=cfg["max_objs"], norm_bbox=self.norm_bbox)

    def loss_by_feat(self, preds: List[Dict[str, torch.Tensor]],
                     batch_gt_instances_3d: list) -> Dict[str, torch.Tensor]:
        """Per task `task{i}.loss_heatmap`, `task{i}.loss_bbox` and (with BGL) `task{i}.loss_gaussian`."""
        targets = self.get_targets(batch_gt_instances_3d, preds[0]["heatmap"].device)
        code_weights = preds[0]["heatmap"].new_tensor(self.train_cfg.get("code_weights", [1.0] * 8))
        losses = {}
        for t, (pred, tgt) in enumerate(zip(preds, targets)):
            if pred["heatmap"].shape != tgt.heatmap.shape:
                raise ValueError(f"task {t}: heatmap prediction {tuple(pred['heatmap'].shape)} does not match the "
                                 f"target {tuple(tgt.heatmap.shape)} from train_cfg.grid_size / out_size_factor")
            heat = _finite(pred["heatmap"]).sigmoid().clamp(_CLIP, 1 - _CLIP)
            num_peaks = tgt.heatmap.eq(1).sum().to(heat.dtype)
            losses[f"task{t}.loss_heatmap"] = self.loss_cls(heat, tgt.heatmap, avg_factor=num_peaks.clamp(min=1))

            code = _finite(torch.cat([pred[k] for k in _REG_KEYS], dim=1))
            code = _gather_cells(code, tgt.ind)  # [B, max_objs, 8]
            mask = tgt.mask.to(code.dtype)
            num_pos = mask.sum()
            weight = mask.unsqueeze(-1) * (~torch.isnan(tgt.anno_box)).to(code.dtype) * code_weights
            losses[f"task{t}.loss_bbox"] = self.loss_bbox(code, tgt.anno_box, weight, avg_factor=num_pos + 1e-4)
            if self.loss_gaussian is not None:
                losses[f"task{t}.loss_gaussian"] = self._box_gaussian_loss(code, tgt, num_pos)
        return losses

    def _box_gaussian_loss(self, code: torch.Tensor, tgt: TaskTargets, num_pos: torch.Tensor) -> torch.Tensor:
        """BGL on the boxes decoded at the GT centre cells, averaged over the positives (spec 5.3 / 5.4)."""
        mask = tgt.mask.reshape(-1)
        code = code.reshape(-1, 8)
        target = tgt.anno_box.reshape(-1, 8)
        delta = code[:, :3] - target[:, :3]
        if not self.bgl_xy_in_cells:
            cfg = self.train_cfg
            cell = delta.new_tensor([cfg["voxel_size"][0] * cfg["out_size_factor"],
                                     cfg["voxel_size"][1] * cfg["out_size_factor"], 1.0])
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

    def predict_by_feat(self, preds: List[Dict[str, torch.Tensor]],
                        batch_input_metas: Optional[list] = None) -> List[InstanceData]:
        """Decode every task, circle-NMS per task, and merge.

        Returns:
            Per frame InstanceData with bboxes_3d [K, 7] (z at the box bottom, yaw in [-pi, pi)),
            scores_3d [K], labels_3d [K] int64 global class ids.
        """
        boxes, scores, labels, keep = self.decode_by_feat(preds)
        return [InstanceData(bboxes_3d=b[k], scores_3d=s[k], labels_3d=lab[k])
                for b, s, lab, k in zip(boxes, scores, labels, keep)]

    def decode_by_feat(self, preds: List[Dict[str, torch.Tensor]]) -> Tuple[torch.Tensor, ...]:
        """`predict_by_feat` before the per-frame selection, as plain tensors (what torch.export can trace).

        Returns:
            boxes [B, M, 7] (z at the box bottom, yaw in [-pi, pi)), scores [B, M], labels [B, M] int64 global
            class ids and keep [B, M] bool (the candidates of every task that pass the filters and the NMS).
        """
        if self.test_cfg is None:
            raise ValueError("CenterHead needs test_cfg (min_radius, post_max_size) to predict")
        boxes, scores, labels, keeps = [], [], [], []
        for t, pred in enumerate(preds):
            dim = pred["dim"].clamp(max=_MAX_LOG_SIZE).exp() if self.norm_bbox else pred["dim"]
            dec = self.bbox_coder.decode(pred["heatmap"].sigmoid(), pred["rot"][:, 0:1], pred["rot"][:, 1:2],
                                         pred["height"], dim, pred["reg"])
            keeps.append(circle_nms(dec["bboxes"][..., :2], dec["mask"], self.test_cfg["min_radius"][t],
                                    self.test_cfg["post_max_size"]))
            boxes.append(dec["bboxes"])
            scores.append(dec["scores"])
            labels.append(dec["labels"] + self.task_class_ids[t][0])
        boxes, scores, labels, keep = (torch.cat(v, dim=1) for v in (boxes, scores, labels, keeps))
        # Gravity centre -> bottom, yaw -> [-pi, pi).
        boxes = torch.cat([boxes[..., :2], boxes[..., 2:3] - boxes[..., 5:6] / 2, boxes[..., 3:6],
                           wrap_angle(boxes[..., 6:7])], dim=-1)
        return boxes, scores, labels, keep
