"""The manifest of an exported OpenVINO folder, `rgd3d_model.json`: what a loader needs besides the models.

A folder of `tools/export.py --backend openvino` holds `preprocess.xml/.bin` (the config's test pipeline:
raw point columns -> the detector's points), `detector.xml/.bin` (those points -> boxes, scores, labels), the
library of the compiled ops as OpenVINO extension ops, this manifest, and `dense.xml/.bin` (the dense network
alone, BEV map -> the head's maps, at the detector's precision: what the convolutions cost, for benchmarks).
Standard library only: the loader runs without torch.
"""
import json
import os
from typing import Dict

MANIFEST_FILE = "rgd3d_model.json"
FORMAT_VERSION = 1
PREPROCESS_MODEL = "preprocess.xml"
DETECTOR_MODEL = "detector.xml"
DENSE_MODEL = "dense.xml"  # the dense network alone, quantized as in the detector: for benchmarks only
# Every manifest has these; the rest (the int8 report, what the folder was made from) is for the user.
REQUIRED_KEYS = ("format_version", "point_dim", "detector_point_dim", "class_names", "point_features",
                 "precision", "preprocess", "ops_library")


def is_exported_folder(path: str) -> bool:
    """Whether `path` is a folder with a manifest (what `deploy.load` and tools/infer.py dispatch on)."""
    return os.path.isdir(path) and os.path.isfile(os.path.join(path, MANIFEST_FILE))


def write_manifest(folder: str, manifest: Dict) -> str:
    """Writes `folder/rgd3d_model.json` through a temporary file and a rename; returns its path."""
    missing = [key for key in REQUIRED_KEYS if key not in manifest]
    if missing:
        raise ValueError(f"the manifest lacks {missing}")
    path = os.path.join(folder, MANIFEST_FILE)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(manifest, f, indent=1, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)
    return path


def read_manifest(folder: str) -> Dict:
    """The manifest of an exported folder, checked: the folder, the manifest, its keys and the files it names.

    Raises:
        FileNotFoundError: no such folder, or a model or library file missing from it.
        ValueError: the folder has no manifest, or the manifest is not valid JSON of this format.
    """
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"exported OpenVINO model folder not found: {folder}")
    path = os.path.join(folder, MANIFEST_FILE)
    if not os.path.isfile(path):
        raise ValueError(f"{folder}: not an exported OpenVINO model folder (no {MANIFEST_FILE}; make one with "
                         f"`python tools/export.py CONFIG CHECKPOINT --backend openvino --out DIR`)")
    try:
        with open(path, encoding="utf-8") as f:
            manifest = json.load(f)
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a valid manifest ({err})") from None
    if not isinstance(manifest, dict):
        raise ValueError(f"{path}: not a valid manifest (a JSON object expected, got {type(manifest).__name__})")
    missing = [key for key in REQUIRED_KEYS if key not in manifest]
    if missing:
        raise ValueError(f"{path}: the manifest lacks {missing}")
    if manifest["format_version"] != FORMAT_VERSION:
        raise ValueError(f"{path}: format version {manifest['format_version']!r}, this loader reads {FORMAT_VERSION}")
    for name in (PREPROCESS_MODEL, DETECTOR_MODEL, PREPROCESS_MODEL[:-4] + ".bin", DETECTOR_MODEL[:-4] + ".bin",
                 manifest["ops_library"]):
        if not os.path.isfile(os.path.join(folder, name)):
            raise FileNotFoundError(f"{folder}: the exported model folder lacks {name}")
    return manifest
