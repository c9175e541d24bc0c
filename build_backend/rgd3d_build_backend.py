"""setuptools' build backend, whose editable wheels also carry the interpreter start-up hook's `.pth`.

A wheel gets `rgd3d_plugin_startup.pth` (the file beside setup.py) from setup.py's build_py. setuptools builds a
PEP 660 editable wheel from its own finder and `.pth` only, and has no public option for one more file at that
wheel's top level (build_py's outputs do not reach it). So `build_editable` adds the file to the wheel setuptools
built, listed in the wheel's RECORD, so that pip uninstalls it with the package. Every other hook is
`setuptools.build_meta`'s own: the in-tree wrapper that setuptools documents for tweaks of its backend
(pyproject.toml's `backend-path`).
"""
import base64
import hashlib
import os
import zipfile

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403  (every hook not defined here is setuptools' own)

STARTUP_PTH = "rgd3d_plugin_startup.pth"
_REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    """PEP 660's hook: setuptools' editable wheel, plus the start-up `.pth` at its top level.

    Returns:
        The wheel's file name in `wheel_directory`.
    """
    name = _setuptools.build_editable(wheel_directory, config_settings, metadata_directory)
    with open(os.path.join(_REPO_ROOT, STARTUP_PTH), "rb") as f:
        add_top_level_file(os.path.join(wheel_directory, name), STARTUP_PTH, f.read())
    return name


def add_top_level_file(wheel_path: str, name: str, data: bytes) -> None:
    """Rewrites the wheel at `wheel_path` with the file `name` (contents `data`) at its top level, listed in its
    RECORD with its sha256 and size (the wheel format's record of every installed file).

    Raises:
        ValueError: if the wheel holds `name` already, or no RECORD.
    """
    with zipfile.ZipFile(wheel_path) as wheel:
        entries = [(info, wheel.read(info)) for info in wheel.infolist()]
    names = [info.filename for info, _ in entries]
    records = [n for n in names if n.endswith(".dist-info/RECORD") and n.count("/") == 1]
    if name in names or len(records) != 1:
        raise ValueError(f"{wheel_path}: expected one RECORD and no {name}, found {names}")
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    partial = wheel_path + ".partial"
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as out:
        for info, content in entries:
            if info.filename == records[0]:
                content = content.rstrip(b"\n") + f"\n{name},sha256={digest},{len(data)}\n".encode()
            out.writestr(info, content)
        out.writestr(name, data)
    os.replace(partial, wheel_path)
