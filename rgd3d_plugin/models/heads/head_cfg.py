"""CenterHead's `train_cfg` and `test_cfg`: each key does what mmdet3d's CenterHead does with it, or is refused.

mmdet3d's shipped CenterPoint configs also set keys its CenterHead never reads. Those are accepted only where
they cannot change anything: a duplicate of a setting the head has elsewhere must agree with it, and a switch
of a behaviour not implemented here must hold its do-nothing value. Every other key raises, by name.
"""
import dataclasses
import math
from typing import Mapping, Optional, Sequence, Tuple

# train_cfg: the keys mmdet3d reads for the targets; these have no default there either.
TRAIN_REQUIRED = ("grid_size", "voxel_size", "out_size_factor", "point_cloud_range", "gaussian_overlap",
                  "min_radius", "max_objs")
# dense_reg multiplies max_objs (mmdet3d: max_objs * dense_reg target slots); code_weights default to ones.
TRAIN_OPTIONAL = ("dense_reg", "code_weights")

# test_cfg keys with mmdet3d's meaning (its 'rotate' path; here they act with 'circle' too).
TEST_HONOURED = ("nms_type", "min_radius", "post_max_size", "score_threshold", "post_center_limit_range",
                 "pre_max_size", "nms_thr")
# Keys mmdet3d's configs carry but nothing reads: duplicates of the coder's settings ...
TEST_DUPLICATES = ("out_size_factor", "voxel_size", "pc_range")
# ... and switches of behaviours not implemented here.
TEST_SWITCHES = ("max_per_img", "max_pool_nms")
NMS_TYPES = ("circle", "rotate")


@dataclasses.dataclass(frozen=True)
class HeadTrainCfg:
    """A checked `train_cfg`: the targets' grid and Gaussians, mmdet3d's meaning of each key.

    Attributes:
        grid_size: (x, y, ...) voxels of the whole range.
        voxel_size: (x, y, ...) metres.
        out_size_factor: the head map's stride in voxels (the coder's).
        point_cloud_range: (x_min, y_min, ...) metres.
        gaussian_overlap: the IoU that sets a target Gaussian's radius.
        min_radius: the smallest target radius, in head-map cells.
        max_objs: target slots per task.
        dense_reg: multiplies max_objs.
        code_weights: one regression loss weight per code entry (code_size values).
    """

    grid_size: Tuple[int, ...]
    voxel_size: Tuple[float, ...]
    out_size_factor: int
    point_cloud_range: Tuple[float, ...]
    gaussian_overlap: float
    min_radius: int
    max_objs: int
    dense_reg: int
    code_weights: Tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class HeadTestCfg:
    """A checked `test_cfg`: the honoured keys, in the order `check_test_cfg` describes.

    Attributes:
        nms_type: 'circle' or 'rotate'.
        post_max_size: the most boxes kept per task after NMS.
        pre_max_size: the best this many candidates enter NMS; None for all.
        score_threshold: keep scores >= it, when > 0.
        post_center_limit_range: (x_min, y_min, z_min, x_max, y_max, z_max) of the kept centres, or None.
        min_radius: one squared centre distance per task (circle NMS); None when not given with 'rotate'.
        nms_thr: the BEV IoU threshold (rotated NMS); None when not given with 'circle'.
    """

    nms_type: str
    post_max_size: int
    pre_max_size: Optional[int]
    score_threshold: float
    post_center_limit_range: Optional[Tuple[float, ...]]
    min_radius: Optional[Tuple[float, ...]]
    nms_thr: Optional[float]


def _tuple(value: Optional[Sequence]) -> Optional[tuple]:
    return None if value is None else tuple(value)


def _check_keys(cfg: Mapping, accepted: Sequence[str], name: str) -> None:
    unknown = [k for k in cfg if k not in accepted]
    if unknown:
        raise ValueError(f"{name} has unknown key(s) {unknown}: CenterHead reads only {list(accepted)}")


def _agree(value: Sequence[float], coder_value: Sequence[float], key: str, coder_key: str, name: str) -> None:
    """A duplicated setting must equal the coder's on the entries both give (x, y at least)."""
    n = min(len(value), len(coder_value))
    if n < 2 or any(not math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
                    for a, b in zip(value[:n], coder_value[:n])):
        raise ValueError(f"{name}.{key} = {list(value)} disagrees with bbox_coder.{coder_key} = "
                         f"{list(coder_value)}; the head decodes with the coder's")


def _positive_int(value, key: str, name: str, allow_none: bool = False) -> None:
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name}.{key} must be a positive int, got {value!r}")


def check_train_cfg(cfg: Mapping, code_size: int, coder) -> HeadTrainCfg:
    """Validates `train_cfg` (mmdet3d's `train_cfg.pts`) and fills the optional keys.

    Args:
        cfg: the config.
        code_size: the regression code length (8, or 10 with velocity).
        coder: the head's CenterPointBBoxCoder, whose voxel size, stride and range the targets must share.

    Returns:
        The checked config, the optional keys filled.
    """
    name = "train_cfg"
    _check_keys(cfg, TRAIN_REQUIRED + TRAIN_OPTIONAL, name)
    missing = [k for k in TRAIN_REQUIRED if k not in cfg]
    if missing:
        raise ValueError(f"{name} is missing {missing}")
    out = dict(cfg)
    out.setdefault("dense_reg", 1)
    if out.get("code_weights") is None:
        out["code_weights"] = [1.0] * code_size
    if len(out["code_weights"]) != code_size:
        raise ValueError(f"{name}.code_weights needs {code_size} values (one per regression code entry), got "
                         f"{list(out['code_weights'])}")
    for key in ("out_size_factor", "max_objs", "dense_reg"):
        _positive_int(out[key], key, name)
    if len(out["grid_size"]) < 2 or len(out["voxel_size"]) < 2 or len(out["point_cloud_range"]) < 2:
        raise ValueError(f"{name}: grid_size, voxel_size and point_cloud_range need (x, y) at least")
    if out["out_size_factor"] != coder.out_size_factor:
        raise ValueError(f"{name}.out_size_factor = {out['out_size_factor']} disagrees with "
                         f"bbox_coder.out_size_factor = {coder.out_size_factor}")
    _agree(out["voxel_size"], coder.voxel_size, "voxel_size", "voxel_size", name)
    _agree(out["point_cloud_range"], coder.pc_range, "point_cloud_range", "pc_range", name)
    return HeadTrainCfg(grid_size=tuple(out["grid_size"]), voxel_size=tuple(out["voxel_size"]),
                        out_size_factor=out["out_size_factor"], point_cloud_range=tuple(out["point_cloud_range"]),
                        gaussian_overlap=out["gaussian_overlap"], min_radius=out["min_radius"],
                        max_objs=out["max_objs"], dense_reg=out["dense_reg"],
                        code_weights=tuple(out["code_weights"]))


def check_test_cfg(cfg: Mapping, num_tasks: int, coder) -> HeadTestCfg:
    """Validates `test_cfg` (mmdet3d's `test_cfg.pts`) and fills the optional keys.

    Honoured, in the order predict applies them to each task's top-K candidates (mmdet3d's 'rotate' path):
    `score_threshold` (keep score >= it, when > 0), `pre_max_size` (the best this many), the NMS (`nms_type`:
    'circle' with the squared distance `min_radius[task]`, or 'rotate' with the BEV IoU `nms_thr`),
    `post_max_size` (the best this many kept), then `post_center_limit_range` (keep centres inside). The
    parameter of the other NMS type is checked and unused, as in mmdet3d (its shipped configs set both).

    Args:
        cfg: the config.
        num_tasks: the head's task count (one `min_radius` each).
        coder: the head's CenterPointBBoxCoder (for the duplicated settings).

    Returns:
        The checked config: every honoured key, None where an optional one is not given.
    """
    name = "test_cfg"
    _check_keys(cfg, TEST_HONOURED + TEST_DUPLICATES + TEST_SWITCHES, name)
    out = {k: cfg[k] for k in TEST_HONOURED if k in cfg}
    out.setdefault("nms_type", "circle")
    if out["nms_type"] not in NMS_TYPES:
        raise ValueError(f"{name}.nms_type must be one of {NMS_TYPES}, got {out['nms_type']!r}")
    if "post_max_size" not in out:
        raise ValueError(f"{name}.post_max_size is required (the most boxes kept per task after NMS)")
    _positive_int(out["post_max_size"], "post_max_size", name)
    out.setdefault("pre_max_size", None)
    _positive_int(out["pre_max_size"], "pre_max_size", name, allow_none=True)
    out.setdefault("score_threshold", 0.0)
    if isinstance(out["score_threshold"], bool) or not isinstance(out["score_threshold"], (int, float)):
        raise ValueError(f"{name}.score_threshold must be a number, got {out['score_threshold']!r}")
    out.setdefault("post_center_limit_range", None)
    if out["post_center_limit_range"] is not None and len(out["post_center_limit_range"]) != 6:
        raise ValueError(f"{name}.post_center_limit_range must have 6 values, got "
                         f"{list(out['post_center_limit_range'])}")
    circle = out["nms_type"] == "circle"
    if "min_radius" in out or circle:
        if "min_radius" not in out:
            raise ValueError(f"{name}.min_radius is required with nms_type='circle' (one squared distance per task)")
        if len(out["min_radius"]) != num_tasks:
            raise ValueError(f"{name}.min_radius needs one value per task ({num_tasks}), got "
                             f"{list(out['min_radius'])}")
    if "nms_thr" in out or not circle:
        if "nms_thr" not in out:
            raise ValueError(f"{name}.nms_thr is required with nms_type='rotate' (the BEV IoU threshold)")
        if not 0.0 <= out["nms_thr"] <= 1.0:
            raise ValueError(f"{name}.nms_thr must lie in [0, 1], got {out['nms_thr']!r}")
    if "out_size_factor" in cfg and cfg["out_size_factor"] != coder.out_size_factor:
        raise ValueError(f"{name}.out_size_factor = {cfg['out_size_factor']} disagrees with "
                         f"bbox_coder.out_size_factor = {coder.out_size_factor}; the head decodes with the coder's")
    if "voxel_size" in cfg:
        _agree(cfg["voxel_size"], coder.voxel_size, "voxel_size", "voxel_size", name)
    if "pc_range" in cfg:
        _agree(cfg["pc_range"], coder.pc_range, "pc_range", "pc_range", name)
    if cfg.get("max_pool_nms", False) is not False:
        raise ValueError(f"{name}.max_pool_nms={cfg['max_pool_nms']!r} is not supported, only False: the "
                         f"decoder takes the top-K of the whole heatmap (ref §19)")
    most = num_tasks * out["post_max_size"]
    cap: Optional[int] = cfg.get("max_per_img")
    if cap is not None and (isinstance(cap, bool) or not isinstance(cap, int) or cap < most):
        raise ValueError(f"{name}.max_per_img={cap!r} would cap the boxes per frame, which CenterHead does not "
                         f"do; it keeps up to {num_tasks} tasks x post_max_size {out['post_max_size']} = {most}: "
                         f"remove max_per_img or set it >= {most}")
    return HeadTestCfg(nms_type=out["nms_type"], post_max_size=out["post_max_size"],
                       pre_max_size=out["pre_max_size"], score_threshold=out["score_threshold"],
                       post_center_limit_range=_tuple(out["post_center_limit_range"]),
                       min_radius=_tuple(out.get("min_radius")), nms_thr=out.get("nms_thr"))
