"""RadarGaussianDet3D: points -> BEV encoder -> SECOND -> SECONDFPN -> 1x1 projection -> CenterHead.

The same class with PillarFeatureNet + PointPillarsScatter in the encoder slots is the CenterPoint-Pillar
baseline.
"""
from typing import Dict, List, Mapping, Optional, Union

import torch
from mmengine.model import BaseModel
from torch import nn

from rgd3d_plugin.models.layers import require_default
from rgd3d_plugin.registry import MODELS, build_nested

from .dense_network import DenseNetwork, dense_features

# mmdet3d's MVXTwoStageDetector parts that this single-modality detector does not have: accepted as None.
_ABSENT_PARTS = ("pts_fusion_layer", "img_backbone", "img_neck", "img_rpn_head", "img_roi_head")


def build_bev_projection(cfg: Optional[dict]) -> Optional[nn.Conv2d]:
    """`dict(in_channels, out_channels)` -> Conv2d 1x1 with bias (ref §13, `pts_bev_proj`), or None."""
    if cfg is None:
        return None
    cfg = dict(cfg)
    cfg.pop("type", None)
    unknown = set(cfg) - {"in_channels", "out_channels"}
    if unknown or len(cfg) != 2:
        raise ValueError(f"pts_bev_proj must be dict(in_channels=..., out_channels=...), got {cfg}")
    return nn.Conv2d(cfg["in_channels"], cfg["out_channels"], kernel_size=1, bias=True)


@MODELS.register_module()
class RadarGaussianDet3D(BaseModel):
    """Single-stage BEV radar detector.

    Args:
        pts_voxel_encoder: the point encoder (PointGaussianEncoder, or PillarFeatureNet with voxels), called as
            `encoder(points=[Tensor[N_i, C]])`, or `encoder(voxels, num_points, coors)` with voxels.
        pts_middle_encoder: the BEV scatter (GaussianSplatScatter or PointPillarsScatter).
        pts_backbone: SECOND.
        pts_neck: SECONDFPN (its first output is used).
        pts_bev_proj: dict(in_channels, out_channels) of the 1x1 projection, or None.
        pts_bbox_head: CenterHead.
        train_cfg, test_cfg: dicts with a `pts` entry handed to the head (mmdet3d's layout).
        data_preprocessor: Det3DDataPreprocessor config.
        authors_init: reproduce the authors' no-op `init_weights` (ref §20): no heatmap prior bias and no
            Kaiming initialisers; only what modules initialise at construction.
        init_cfg: mmengine init config.
        pts_fusion_layer, img_backbone, img_neck, img_rpn_head, img_roi_head: mmdet3d's
            MVXTwoStageDetector parts; only None (no camera branch).

    Every part is built in this plugin's scope (see `rgd3d_plugin.registry.build_nested`), so the detector
    built from an mmdet3d config, inside mmdet3d's default scope, is made of this plugin's components.
    """

    def __init__(self, pts_voxel_encoder: dict, pts_middle_encoder: dict, pts_backbone: dict,
                 pts_bbox_head: dict, pts_neck: Optional[dict] = None, pts_bev_proj: Optional[dict] = None,
                 train_cfg: Optional[Mapping] = None, test_cfg: Optional[Mapping] = None,
                 data_preprocessor: Optional[dict] = None, authors_init: bool = False,
                 init_cfg: Union[dict, list, None] = None, pts_fusion_layer: Optional[dict] = None,
                 img_backbone: Optional[dict] = None, img_neck: Optional[dict] = None,
                 img_rpn_head: Optional[dict] = None, img_roi_head: Optional[dict] = None) -> None:
        absent = dict(pts_fusion_layer=pts_fusion_layer, img_backbone=img_backbone, img_neck=img_neck,
                      img_rpn_head=img_rpn_head, img_roi_head=img_roi_head)
        for name in _ABSENT_PARTS:
            require_default("RadarGaussianDet3D", name, absent[name], None, "it has no camera branch")
        for name, cfg in (("train_cfg", train_cfg), ("test_cfg", test_cfg)):
            unknown = sorted(set(cfg or {}) - {"pts"})
            if unknown:
                raise ValueError(f"RadarGaussianDet3D: {name} has unknown key(s) {unknown}; only 'pts' (the "
                                 f"head's settings) is read")
        # Built here: BaseModel would look the type up in mmengine's root registry, outside this scope.
        preprocessor = build_nested(MODELS, dict(data_preprocessor or dict(type="Det3DDataPreprocessor")),
                                    key="data_preprocessor")
        super().__init__(data_preprocessor=preprocessor, init_cfg=init_cfg)
        self.pts_voxel_encoder = build_nested(MODELS, pts_voxel_encoder, key="pts_voxel_encoder")
        self.pts_middle_encoder = build_nested(MODELS, pts_middle_encoder, key="pts_middle_encoder")
        self._check_encoder_matches_scatter()
        self.pts_backbone = build_nested(MODELS, pts_backbone, key="pts_backbone")
        self.pts_neck = build_nested(MODELS, pts_neck, key="pts_neck") if pts_neck else None
        self.pts_bev_proj = build_bev_projection(pts_bev_proj)
        head = dict(pts_bbox_head)
        head.update(train_cfg=(train_cfg or {}).get("pts"), test_cfg=(test_cfg or {}).get("pts"))
        self.pts_bbox_head = build_nested(MODELS, head, key="pts_bbox_head")
        self.authors_init = authors_init

    def _check_encoder_matches_scatter(self) -> None:
        """The encoder's optional `point_cloud_range` / `output_shape` (the authors' vocabulary) must be the
        scatter's: the scatter is what uses them."""
        for attr in ("point_cloud_range", "output_shape"):
            mine = getattr(self.pts_voxel_encoder, attr, None)
            theirs = getattr(self.pts_middle_encoder, attr, None)
            if mine is not None and theirs is not None and [float(v) for v in mine] != [float(v) for v in theirs]:
                raise ValueError(f"pts_voxel_encoder.{attr} = {list(mine)} disagrees with pts_middle_encoder.{attr} "
                                 f"= {list(theirs)}; the scatter's is the one used")

    def init_weights(self) -> None:
        """The working initialisation, or nothing with `authors_init` (ref §20)."""
        if not self.authors_init:
            super().init_weights()

    @staticmethod
    def _batch_size(inputs: dict) -> int:
        points = inputs.get("points")
        if not isinstance(points, (list, tuple)) or not points:
            raise ValueError("inputs['points'] must be a non-empty list of per-frame point tensors")
        return len(points)

    def bev_map(self, inputs: dict) -> torch.Tensor:
        """The encoder and the scatter: points (or voxels) -> the BEV map the backbone takes.

        Args:
            inputs: dict(points=[Tensor[N_i, C]]) and, for voxel encoders, voxels=dict(voxels [M, P, C],
                num_points [M], coors [M, 4] (batch, z, y, x)).

        Returns:
            [B, C_bev, H, W].
        """
        batch_size = self._batch_size(inputs)
        if "voxels" in inputs:
            vox = inputs["voxels"]
            feats = self.pts_voxel_encoder(vox["voxels"], vox["num_points"], vox["coors"])
            return self.pts_middle_encoder(feats, vox["coors"], batch_size)
        return self.pts_middle_encoder(self.pts_voxel_encoder(points=inputs["points"]), batch_size=batch_size)

    def extract_feat(self, inputs: dict) -> torch.Tensor:
        """BEV features for the head: `bev_map`, then the backbone, the neck and the projection.

        Returns:
            [B, C_head, H, W].
        """
        return dense_features(self.pts_backbone, self.pts_neck, self.pts_bev_proj, self.bev_map(inputs))

    def dense_network(self) -> DenseNetwork:
        """The convolutional part (backbone, neck, projection, head) as one module over the detector's own parts:
        BEV map -> the head's maps. With `bev_map` and `decode`, the interface the exporters use."""
        return DenseNetwork(self.pts_backbone, self.pts_neck, self.pts_bev_proj, self.pts_bbox_head)

    def set_dense_network(self, dense: DenseNetwork) -> None:
        """Makes `dense`'s parts the detector's (e.g. a rewritten copy of `dense_network()`)."""
        self.pts_backbone, self.pts_neck, self.pts_bev_proj = dense.backbone, dense.neck, dense.bev_proj
        self.pts_bbox_head = dense.head

    def decode(self, maps: List[Dict[str, torch.Tensor]]):
        """The head's maps -> boxes [B, M, 7], scores [B, M], labels [B, M] and keep [B, M] (the candidates that
        pass the score filter and the circle NMS): `pts_bbox_head.decode_by_feat`."""
        return self.pts_bbox_head.decode_by_feat(maps)

    def forward(self, inputs: dict, data_samples: Optional[list] = None,
                mode: str = "tensor") -> Union[Dict[str, torch.Tensor], list]:
        """mode 'loss' -> dict of losses; 'predict' -> data samples with `pred_instances_3d`;
        'tensor' -> the head's raw per-task outputs."""
        if mode == "loss":
            return self.loss(inputs, data_samples)
        if mode == "predict":
            return self.predict(inputs, data_samples)
        if mode == "tensor":
            return self.pts_bbox_head(self.extract_feat(inputs))
        raise ValueError(f"mode must be 'loss', 'predict' or 'tensor', got {mode!r}")

    def _check_samples(self, inputs: dict, data_samples: Optional[list]) -> list:
        batch_size = self._batch_size(inputs)
        if data_samples is None or len(data_samples) != batch_size:
            raise ValueError(f"data_samples must hold one Det3DDataSample per frame ({batch_size}), got "
                             f"{None if data_samples is None else len(data_samples)}")
        return data_samples

    def loss(self, inputs: dict, data_samples: list) -> Dict[str, torch.Tensor]:
        """Losses of the head for a batch with `gt_instances_3d`."""
        data_samples = self._check_samples(inputs, data_samples)
        return self.pts_bbox_head.loss(self.extract_feat(inputs), data_samples)

    def predict(self, inputs: dict, data_samples: list) -> List:
        """Predictions stored in each sample's `pred_instances_3d` (radar frame, z at the box bottom).
        Frames without points get no predictions."""
        data_samples = self._check_samples(inputs, data_samples)
        results = self.pts_bbox_head.predict(self.extract_feat(inputs), data_samples)
        for sample, result, points in zip(data_samples, results, inputs["points"]):
            sample.pred_instances_3d = result if points.shape[0] else result[:0]
        return data_samples
