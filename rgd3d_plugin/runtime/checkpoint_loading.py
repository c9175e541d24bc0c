"""Loading mmengine checkpoints with `torch.load(weights_only=True)` and an explicit allow-list.

torch >= 2.6 loads with `weights_only=True` by default, which refuses the few non-tensor types that
mmengine itself writes into checkpoints (its `HistoryBuffer` in `message_hub`, numpy arrays, scalars and
dtypes), and mmengine 0.10's local loader passes nothing, so resume and `load_from` fail. Here those
types, and only those, are allowed, within the load (`torch.serialization.safe_globals`); everything
else a pickle could name, e.g. a function a crafted `__reduce__` would call, is refused before anything
runs. A user who trusts a file that needs more opts out knowingly with `RGD3D_ALLOW_UNSAFE_CHECKPOINTS=1`
(the tools' `--allow-unsafe-checkpoints`), which loads it with `weights_only=False` and logs a warning.

`import rgd3d_plugin` installs `load_from_local_safe` as mmengine's loader for local paths.
"""
import contextlib
import logging
import os
import os.path as osp
import pickle
import re
from _compat_pickle import IMPORT_MAPPING, NAME_MAPPING  # the Python 2 names that protocol-2 pickles write
from typing import List

import numpy as np
import torch
from mmengine.logging import HistoryBuffer, print_log

UNSAFE_ENV = "RGD3D_ALLOW_UNSAFE_CHECKPOINTS"
_TRUE, _FALSE = ("1", "true", "yes", "on"), ("", "0", "false", "no", "off")


class UnsafeCheckpointError(pickle.UnpicklingError):
    """A checkpoint whose pickle names something outside the allow-list (it was not loaded)."""


# What torch's weights-only unpickler says of bytes that are no pickle stream (e.g. a text file named .pth).
_NOT_A_PICKLE = "Unsupported operand"


def _numpy_multiarray():
    try:
        from numpy._core import multiarray  # numpy 2 (and the forward-compatible names of numpy 1.26)
    except ImportError:  # older numpy 1
        from numpy.core import multiarray
    return multiarray


# The HistoryBuffer methods its pickled state names (`statistics_methods`), as getattr(HistoryBuffer, name).
_HISTORY_BUFFER_STATISTICS = ("min", "max", "current", "mean")


def _history_buffer_statistic(owner, name: str):
    """The only `getattr` a checkpoint may call: HistoryBuffer's own statistics methods."""
    if owner is HistoryBuffer and name in _HISTORY_BUFFER_STATISTICS:
        return getattr(HistoryBuffer, name)
    raise pickle.UnpicklingError(f"getattr({owner!r}, {name!r}) is not an attribute mmengine writes into "
                                 f"checkpoints (only HistoryBuffer's {', '.join(_HISTORY_BUFFER_STATISTICS)})")


def checkpoint_globals() -> List:
    """The allow-list: what mmengine and numpy put into a checkpoint, under the names numpy 1 and 2 write.

    - `mmengine.logging.HistoryBuffer`: the message hub's logged scalars; its state names its statistics
      methods as `getattr(HistoryBuffer, 'min')`, so `builtins.getattr` maps to a function that allows
      exactly those four attributes of that one class;
    - numpy arrays (`ndarray`, its `_reconstruct`, `dtype`), numpy scalars (`scalar`) and the dtype
      classes of numpy's builtin types (`numpy.dtypes.Float64DType`, ...): since numpy 1.25 a dtype's
      class is one of these, and rebuilding a dtype's state checks its class.
    numpy 1 writes `numpy.core.multiarray.*`, numpy 2 `numpy._core.multiarray.*`: both names map to the
    installed numpy's functions, so a checkpoint written under either loads under either.
    """
    multiarray = _numpy_multiarray()
    allowed = [HistoryBuffer, (_history_buffer_statistic, "builtins.getattr"), np.ndarray, np.dtype]
    for module in ("numpy.core.multiarray", "numpy._core.multiarray"):
        allowed += [(multiarray._reconstruct, f"{module}._reconstruct"), (multiarray.scalar, f"{module}.scalar")]
    if hasattr(np, "dtypes"):  # numpy >= 1.25
        allowed += sorted({type(np.dtype(code)) for code in np.typecodes["All"]}, key=lambda c: c.__name__)
    return allowed


@contextlib.contextmanager
def _allowed_during_load():
    """The allow-list added for the duration of a load; entries the user had allowed stay allowed after it."""
    already = set(torch.serialization.get_safe_globals())
    with torch.serialization.safe_globals([g for g in checkpoint_globals() if g not in already]):
        yield


def _unsafe_allowed(allow_unsafe) -> bool:
    if allow_unsafe is not None:
        return bool(allow_unsafe)
    value = os.environ.get(UNSAFE_ENV, "").strip().lower()
    if value not in _TRUE + _FALSE:
        raise ValueError(f"{UNSAFE_ENV}={os.environ[UNSAFE_ENV]!r}: expected 1 or 0")
    return value in _TRUE


def _global_name(entry) -> str:
    return entry[1] if isinstance(entry, tuple) else f"{entry.__module__}.{entry.__qualname__}"


def _python3_name(name: str) -> str:
    """`commands.check_call` -> `subprocess.check_call`: the name unpickling would resolve."""
    module, _, attr = name.rpartition(".")
    module, attr = NAME_MAPPING.get((module, attr), (IMPORT_MAPPING.get(module, module), attr))
    return f"{module}.{attr}"


def _refused(filename: str, err: Exception) -> str:
    """What the pickle needs beyond the allow-list (its GLOBAL names), else torch's reason for refusing it."""
    allowed = {_global_name(g) for g in checkpoint_globals()}
    try:
        needed = {_python3_name(n) for n in torch.serialization.get_unsafe_globals_in_checkpoint(filename)}
    except Exception:  # noqa: BLE001 (a file torch cannot scan: fall back on its message)
        needed = set()
    if needed - allowed:
        return ", ".join(f"`{name}`" for name in sorted(needed - allowed))
    reason = re.search(r"WeightsUnpickler error:\s*(.+?)(?:\n|$)", str(err))
    return reason.group(1) if reason else "an object outside the allow-list"


def load_from_local_safe(filename: str, map_location=None, *, allow_unsafe=None):
    """Loads a local checkpoint with `weights_only=True` and the allow-list of `checkpoint_globals()`.

    Args:
        filename: path of the checkpoint file (`~` is expanded).
        map_location: as for `torch.load`.
        allow_unsafe: when the file needs more than the allow-list, load it with full unpickling (after a
            logged warning) instead of refusing it; None reads `$RGD3D_ALLOW_UNSAFE_CHECKPOINTS`.

    Returns:
        The checkpoint object (for mmengine: a dict with `meta`, `state_dict`, `message_hub`, ...).

    Raises:
        FileNotFoundError: if `filename` is not a file.
        RuntimeError: if the file is not a readable torch checkpoint (e.g. truncated).
        UnsafeCheckpointError: if its pickle names anything outside the allow-list and unsafe loading
            is not allowed; the message names it and says how to opt out.
    """
    filename = osp.expanduser(filename)
    if not osp.isfile(filename):
        raise FileNotFoundError(f"checkpoint {filename} can not be found")
    try:
        with _allowed_during_load():
            return torch.load(filename, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as err:
        if _NOT_A_PICKLE in str(err):  # bytes that are no pickle at all: unreadable, not unsafe
            raise RuntimeError(f"checkpoint {filename} is not a readable torch checkpoint: {err}") from err
        refused = err
    except (RuntimeError, EOFError, OSError) as err:
        raise RuntimeError(f"checkpoint {filename} is not a readable torch checkpoint: {err}") from err
    needs = _refused(filename, refused)
    if not _unsafe_allowed(allow_unsafe):
        raise UnsafeCheckpointError(
            f"{filename} is not a plain checkpoint: its pickle needs {needs}, which is none of "
            f"the tensor, mmengine and numpy types that checkpoints hold, and unpickling it could run code. "
            f"Nothing was loaded. If you trust this file and where it came from, load it anyway with "
            f"{UNSAFE_ENV}=1 (tools: --allow-unsafe-checkpoints), which unpickles everything "
            f"(torch.load(weights_only=False)).") from refused
    print_log(f"{filename} is not a plain checkpoint (its pickle needs {needs}); loading it with full "
              f"unpickling, as allowed ({UNSAFE_ENV}=1 or allow_unsafe=True): this runs any code the file holds",
              logger="current", level=logging.WARNING)
    return torch.load(filename, map_location=map_location, weights_only=False)


def install_checkpoint_loader() -> None:
    """Makes `load_from_local_safe` mmengine's loader for local paths (the empty prefix; idempotent)."""
    # Imported here: this module must not import mmengine.runner (whose import runs this function).
    from mmengine.runner.checkpoint import CheckpointLoader

    CheckpointLoader.register_scheme(prefixes="", loader=load_from_local_safe, force=True)
