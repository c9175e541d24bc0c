"""Where the real sample frames live: `$RGD3D_SHARED_DATA`, else `../shared/data`."""
import os
import pathlib
from typing import Optional, Union

SHARED_DATA_ENV = "RGD3D_SHARED_DATA"


def shared_data_dir(base: Optional[Union[str, os.PathLike]] = None) -> pathlib.Path:
    """The folder of the real sample frames (`vod_example/`, `tj4d_sample/`); it may not exist.

    `$RGD3D_SHARED_DATA` when it is set and not empty; otherwise `../shared/data` relative to `base`.
    Installed code passes no `base` (the current directory: a command typed in the repository root
    finds `../shared/data` as the docs say); tools, dev scripts and tests pass their checkout's root.

    Args:
        base: the folder `../shared/data` is relative to (default: the current directory).
    """
    override = os.environ.get(SHARED_DATA_ENV)
    if override:
        return pathlib.Path(override)
    root = os.fspath(base) if base is not None else os.getcwd()
    return pathlib.Path(os.path.abspath(os.path.join(root, os.pardir, "shared", "data")))
