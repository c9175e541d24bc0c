"""Loading mmengine checkpoints with `torch.load(weights_only=True)` and an explicit allow-list.

torch >= 2.6 loads with `weights_only=True` by default, which refuses the few non-tensor types that
mmengine itself writes into checkpoints (its `HistoryBuffer` in `message_hub`, numpy arrays, scalars and
dtypes), and mmengine 0.10's local loader passes nothing, so resume and `load_from` fail. Here those
types, and only those, are allowed, within the load (`torch.serialization.safe_globals`); everything
else a pickle could name, e.g. a function a crafted `__reduce__` would call, is refused before anything
runs. A user who trusts a file that needs more opts out knowingly with `RGD3D_ALLOW_UNSAFE_CHECKPOINTS=1`
(the tools' `--allow-unsafe-checkpoints`), which loads it with `weights_only=False` and logs a warning.

`import rgd3d_plugin` installs `load_from_local_safe` as mmengine's loader for local paths
(rgd3d_plugin/integration/checkpoint_loader.py).
"""
import contextlib
import logging
import os
import os.path as osp
import pickle
import re
from _compat_pickle import IMPORT_MAPPING, NAME_MAPPING  # the Python 2 names that protocol-2 pickles write
from typing import List, Mapping, Optional

import numpy as np
import torch
from mmengine.logging import HistoryBuffer, print_log

UNSAFE_ENV = "RGD3D_ALLOW_UNSAFE_CHECKPOINTS"
_TRUE, _FALSE = ("1", "true", "yes", "on"), ("", "0", "false", "no", "off")


class UnsafeCheckpointError(pickle.UnpicklingError, ValueError):
    """A checkpoint whose pickle names something outside the allow-list (it was not loaded). A ValueError too:
    for the tools, a diagnosed bad input (`rgd3d_plugin.cli.errors`)."""


class UnreadableCheckpointError(ValueError, RuntimeError):
    """A file that is no torch checkpoint (empty, truncated, text or other bytes), or one that holds no dict:
    nothing was loaded. A RuntimeError too, as this loader raised before."""


# What torch's weights-only unpickler says of bytes that are no pickle stream (e.g. a text file named .pth),
# and how it words a refused object (the only refusals of a file that is no zip checkpoint it can scan).
_NOT_A_PICKLE = "Unsupported operand"
_GLOBAL_REFUSAL = re.compile(r"(?i)global|getattr|not an allowed|unsupported class")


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


def _refusal(filename: str, err: Exception) -> Optional[str]:
    """What makes the file unsafe to unpickle (the GLOBAL names its pickle needs beyond the allow-list, else
    torch's reason for refusing it), or None when the file is no readable checkpoint at all."""
    if not isinstance(err, pickle.UnpicklingError) or _NOT_A_PICKLE in str(err):
        return None  # truncated, empty, text or other bytes: torch fails before judging any object
    allowed = {_global_name(g) for g in checkpoint_globals()}
    try:
        needed = {_python3_name(n) for n in torch.serialization.get_unsafe_globals_in_checkpoint(filename)}
    except Exception:  # noqa: BLE001 (no zip checkpoint torch can scan: judge by its message alone)
        needed = None
    if needed and needed - allowed:
        return ", ".join(f"`{name}`" for name in sorted(needed - allowed))
    reason = re.search(r"WeightsUnpickler error:\s*(.+?)(?:\n|$)", str(err))
    if reason is None or (needed is None and not _GLOBAL_REFUSAL.search(reason.group(1))):
        return None  # a pickle torch could not even read: bytes that only look like one
    return reason.group(1)


def _unreadable(filename: str, err: Exception) -> UnreadableCheckpointError:
    """The error for a file torch cannot read, with the gist of torch's reason (not its advice to unpickle
    everything, which is no help for a file that is no checkpoint)."""
    size = osp.getsize(filename)
    if size == 0:
        return UnreadableCheckpointError(f"checkpoint {filename} is not a readable torch checkpoint: it is empty")
    text = " ".join(str(err).split())
    reason = re.search(r"WeightsUnpickler error:\s*(.+?)(?: Check the | Please file|$)", text)
    why = reason.group(1) if reason else text.split(". ")[0]
    return UnreadableCheckpointError(f"checkpoint {filename} is not a readable torch checkpoint ({size} bytes, "
                                     f"truncated or another kind of file): {type(err).__name__}: {why}")


def _a_dict(checkpoint, filename: str):
    """`checkpoint`, which must be a dict (what mmengine, torch and every loader of a state dict expect)."""
    if not isinstance(checkpoint, Mapping):
        raise UnreadableCheckpointError(f"checkpoint {filename} holds a {type(checkpoint).__name__}, not the dict a "
                                        f"checkpoint is")
    return checkpoint


def load_from_local_safe(filename: str, map_location=None, *, allow_unsafe=None):
    """Loads a local checkpoint with `weights_only=True` and the allow-list of `checkpoint_globals()`.

    Args:
        filename: path of the checkpoint file (`~` is expanded).
        map_location: as for `torch.load`.
        allow_unsafe: when the file needs more than the allow-list, load it with full unpickling (after a
            logged warning) instead of refusing it; None reads `$RGD3D_ALLOW_UNSAFE_CHECKPOINTS`.

    Returns:
        The checkpoint: a dict (for mmengine: `meta`, `state_dict`, `message_hub`, ...; or a bare state dict).

    Raises:
        FileNotFoundError: if `filename` is not a file.
        UnreadableCheckpointError: if the file is no torch checkpoint (empty, truncated, text, other bytes)
            or holds something other than a dict; the message names the file.
        UnsafeCheckpointError: if its pickle names anything outside the allow-list and unsafe loading
            is not allowed; the message names it and says how to opt out.
    """
    filename = osp.expanduser(filename)
    if not osp.isfile(filename):
        raise FileNotFoundError(f"checkpoint {filename} can not be found")
    try:
        with _allowed_during_load():
            checkpoint = torch.load(filename, map_location=map_location, weights_only=True)
    except Exception as err:  # noqa: BLE001 (whatever a file of junk makes the unpickler raise: classified here)
        refused, needs = err, _refusal(filename, err)
    else:
        return _a_dict(checkpoint, filename)
    if needs is None:
        raise _unreadable(filename, refused) from refused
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
    return _a_dict(torch.load(filename, map_location=map_location, weights_only=False), filename)
