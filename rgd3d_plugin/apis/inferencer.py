"""`RadarDet3DInferencer`: mmengine's BaseInferencer for point files, folders and arrays, writing results.

    inferencer = RadarDet3DInferencer("configs/demo/rgd3d_demo.py", "epoch_2.pth", calib="calib.txt")
    inferencer(["frame.bin", "more_frames/"], out_dir="outputs", draw_bev=True)

Frames are processed and written one batch at a time (a long run keeps what it has written if stopped).
Per frame: `<out_dir>/<id>.json` (boxes, scores, labels, class names, config, checkpoint), with a calibration
`<out_dir>/kitti/<id>.txt` (KITTI label lines in the camera frame, with scores), and with `draw_bev`
`<out_dir>/<id>_bev.png`.
"""
import json
import os
from typing import Dict, List, Optional, Sequence

import torch
from mmengine.config import Config
from mmengine.dataset import pseudo_collate
from mmengine.infer import BaseInferencer
from mmengine.logging import print_log
from mmengine.utils import ProgressBar

from rgd3d_plugin.precision import model_precision
from rgd3d_plugin.registry import INFERENCERS
from rgd3d_plugin.visualization import save_bev

from .inference import init_detector
from .pipeline import Calib, FramePipeline
from .point_files import POINT_EXTENSIONS
from .results import frame_record, kitti_limit_range, write_json, write_kitti


def expand_inputs(inputs) -> List:
    """Files, folders (their point files, sorted) and arrays -> a flat list of files and arrays.

    Raises:
        FileNotFoundError: a path that does not exist.
        ValueError: a folder without point files.
    """
    items = inputs if isinstance(inputs, (list, tuple)) else [inputs]
    flat: List = []
    for item in items:
        if isinstance(item, (str, os.PathLike)):
            path = os.fspath(item)
            if os.path.isdir(path):
                files = sorted(os.path.join(path, f) for f in os.listdir(path)
                               if os.path.splitext(f)[1].lower() in POINT_EXTENSIONS)
                if not files:
                    raise ValueError(f"{path}: the folder holds no point files ({', '.join(POINT_EXTENSIONS)})")
                flat.extend(files)
            elif not os.path.exists(path):
                raise FileNotFoundError(f"input not found: {path}")
            else:
                flat.append(path)
        else:
            flat.append(item)
    return flat


def frame_ids(items: Sequence) -> List[str]:
    """File names without extension, `<index>` (6 digits) for arrays; ValueError when two frames share an id
    (their output files would overwrite each other)."""
    ids = [os.path.splitext(os.path.basename(os.fspath(x)))[0] if isinstance(x, (str, os.PathLike)) else f"{i:06d}"
           for i, x in enumerate(items)]
    seen: Dict[str, int] = {}
    for i, frame in enumerate(ids):
        if frame in seen:
            first, second = (items[j] if isinstance(items[j], (str, os.PathLike)) else f"array #{j}"
                             for j in (seen[frame], i))
            raise ValueError(f"two inputs have the frame id '{frame}' ({first} and {second}): their results would "
                             f"overwrite each other; run them into different --out-dir folders")
        seen[frame] = i
    return ids


@INFERENCERS.register_module()
class RadarDet3DInferencer(BaseInferencer):
    """Detection on a user's radar frames, with mmengine's inferencer interface.

    Args:
        model: the config file (or Config).
        weights: the checkpoint (None: random weights, logged).
        device: 'cpu', 'cuda', ... (default: cuda when available).
        scope: the registry scope (default 'rgd3d_plugin').
        show_progress: a progress bar over the frames.
        precision: 'fp32' or 'bf16' (see `init_detector`).
        calib: a KITTI calibration file, a folder of `<frame id>.txt` or a calibration dict: the points outside
            the camera's view are dropped, and KITTI label files are written.
        image_shape: (H, W) of the camera image (default: the dataset's camera).
        pcd_fields: the PCD field names of the config's point columns.
        cfg_options: config overrides.
    """

    preprocess_kwargs: set = set()
    forward_kwargs: set = set()
    visualize_kwargs: set = {"draw_bev"}
    postprocess_kwargs: set = {"print_result", "out_dir", "score_thr"}  # out_dir and score_thr: visualize too

    def __init__(self, model, weights: Optional[str] = None, device: Optional[str] = None,
                 scope: Optional[str] = "rgd3d_plugin", show_progress: bool = True, precision: str = "fp32",
                 calib: Calib = None, image_shape: Optional[Sequence[int]] = None,
                 pcd_fields: Optional[Sequence[str]] = None, cfg_options: Optional[dict] = None) -> None:
        self._precision = precision
        self._calib, self._image_shape, self._pcd_fields = calib, image_shape, pcd_fields
        self._cfg_options = cfg_options
        self._weights = weights
        if device is None:
            device = "cuda" if torch.cuda.is_available() else "cpu"
        super().__init__(model=model, weights=weights, device=device, scope=scope, show_progress=show_progress)
        self.class_names = list(self.model.dataset_meta["classes"])
        self.limit_range = kitti_limit_range(self.model.cfg)

    def _init_model(self, cfg, weights: Optional[str], device: str = "cpu") -> torch.nn.Module:
        """`init_detector` (safe checkpoint loading, precision), instead of the base class's loader."""
        if not isinstance(cfg, Config) or not cfg.filename:
            raise ValueError("RadarDet3DInferencer needs a config file or a Config read from one (the config "
                             "stored in a checkpoint is not used)")
        return init_detector(cfg, weights, device, self._cfg_options, self._precision)

    def _init_pipeline(self, cfg) -> FramePipeline:
        return FramePipeline(self.model.cfg, self._calib, self._image_shape, self._pcd_fields)

    def _init_collate(self, cfg):
        return pseudo_collate  # the test loaders' collate; batches give the same boxes up to float rounding

    def _init_visualizer(self, cfg):
        return None  # pictures come from rgd3d_plugin.visualization (see `visualize`)

    def __call__(self, inputs, return_datasamples: bool = False, batch_size: int = 1, out_dir: str = "",
                 score_thr: float = 0.0, draw_bev: bool = False, print_result: bool = False) -> dict:
        """Runs the detector on every frame, writing each batch's files before the next batch runs.

        Args:
            inputs: a point file, a folder of them, an array / tensor [N, D], or a list of those.
            return_datasamples: return the Det3DDataSamples instead of JSON-ready dicts.
            batch_size: frames per forward pass (the same boxes at any size, up to float rounding).
            out_dir: where the files go ('' writes nothing).
            score_thr: the lowest score kept in the outputs.
            draw_bev: write `<id>_bev.png`.
            print_result: print each frame's dict.

        Returns:
            dict(predictions=[per frame: a dict as in `<id>.json`, or a Det3DDataSample], visualization=[the
            written picture paths, or None per frame]).
        """
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        items = expand_inputs(inputs)
        ids = frame_ids(items)
        if out_dir:
            os.makedirs(out_dir, exist_ok=True)
        progress = ProgressBar(len(items)) if self.show_progress and len(items) > 1 else None
        results = dict(predictions=[], visualization=[])
        for start in range(0, len(items), batch_size):
            chunk = list(zip(items[start:start + batch_size], ids[start:start + batch_size]))
            data = [self.pipeline(item, frame) for item, frame in chunk]
            preds = self.forward(self.collate_fn(data))
            vis = self.visualize(data, preds, draw_bev=draw_bev, out_dir=out_dir, score_thr=score_thr)
            out = self.postprocess(preds, vis, return_datasamples, print_result=print_result, out_dir=out_dir,
                                   score_thr=score_thr)
            for key in results:
                results[key].extend(out[key])
            if progress is not None:
                progress.update(len(chunk))
        return results

    @torch.no_grad()
    def forward(self, inputs: dict, **kwargs) -> list:
        """`test_step` of a collated batch."""
        return self.model.test_step(inputs)

    def visualize(self, inputs: list, preds: list, show: bool = False, draw_bev: bool = False, out_dir: str = "",
                  score_thr: float = 0.0) -> List[Optional[str]]:
        """`<out_dir>/<id>_bev.png` per frame when `draw_bev` (points, predicted boxes, the ego radar)."""
        if not (draw_bev and out_dir):
            return [None] * len(preds)
        paths = []
        pc_range = self.model.cfg.get("point_cloud_range")
        for data, pred in zip(inputs, preds):
            inst = pred.pred_instances_3d
            frame = pred.metainfo["sample_idx"]
            paths.append(save_bev(os.path.join(out_dir, f"{frame}_bev.png"), data["inputs"]["points"], None,
                                  inst.bboxes_3d, inst.scores_3d, pc_range, score_thr, title=f"frame {frame}"))
        return paths

    def postprocess(self, preds: list, visualization: list, return_datasample: bool = False,
                    print_result: bool = False, out_dir: str = "", score_thr: float = 0.0) -> dict:
        """Writes `<id>.json` and, with a calibration, `kitti/<id>.txt`; returns the predictions."""
        config = os.path.abspath(self.model.cfg.filename)
        records = []
        for pred in preds:
            record = frame_record(pred, self.class_names, score_thr, config,
                                  os.path.abspath(self._weights) if self._weights else None,
                                  model_precision(self.model))
            if out_dir:
                write_json(out_dir, record)
                write_kitti(out_dir, pred, self.class_names, score_thr, self.limit_range)
            if print_result:
                print_log(json.dumps(record), logger="current")
            records.append(record)
        return dict(predictions=preds if return_datasample else records, visualization=visualization)
