"""Shape, dtype and device checks of tensor arguments, shared by the ops' Python wrappers and their fake kernels.

One call checks one argument, in this order: a Tensor (TypeError), its shape (ValueError), its dtype
(TypeError), its device (ValueError). Each message names the op, the argument, what was expected and what
came, e.g. `bev_gaussian_splat: scales must have shape [N, 3] = [5, 3], got [4, 3]`.

A fake kernel passes `fake=True`: the checks then go through `torch._check_with`, which turns a condition on a
data-dependent size (a fake tensor of torch.export) into an assertion at run time instead of failing the trace.
A wrapper keeps plain comparisons, which torch.compile traces into guards.
"""
from typing import Callable, Optional, Sequence, Tuple, Union

import torch
from torch import Tensor

# A dimension: a size (int or SymInt) it must have; a name (any size, e.g. "C"); or (name, size).
Dim = Union[int, torch.SymInt, str, Tuple[str, Union[int, torch.SymInt]]]
DTypes = Union[torch.dtype, Sequence[torch.dtype], None]

FLOATS = (torch.float32, torch.float64)


def check_tensor(op: str, name: str, value, shape: Sequence[Dim], dtypes: DTypes = None,
                 like: Optional[Tuple[str, Tensor]] = None, *, note: str = "", fake: bool = False) -> None:
    """Checks that `value` is a Tensor of the given shape, dtype and device.

    Args:
        op: the op (or part) named first in every message.
        name: the argument, as the caller knows it.
        value: what was passed.
        shape: one Dim per dimension, e.g. ("N", 3) for [N, 3] with any N, (("N", n), 3) for [N, 3] with N = n.
        dtypes: the allowed dtype(s); None: the dtype of `like`'s tensor (or any dtype without `like`).
        like: (name, tensor) whose device `value` must be on (and whose dtype it must have when dtypes is None).
        note: what the dimensions mean, written after the expected shape, e.g. "(batch, z, y, x)".
        fake: called from a fake kernel (see the module docstring).

    Raises:
        TypeError: not a Tensor, or another dtype.
        ValueError: another shape, or another device than `like`'s.
    """
    require = _deferred if fake else _now
    require(isinstance(value, Tensor), TypeError, lambda: f"{op}: {name} must be a Tensor, got {type(value).__name__}")
    _check_shape(op, name, value, shape, note, require)
    if dtypes is None and like is not None:
        _check_dtype(op, name, value, (like[1].dtype,), f", the dtype of {like[0]}", require)
    elif dtypes is not None:
        _check_dtype(op, name, value, (dtypes,) if isinstance(dtypes, torch.dtype) else tuple(dtypes), "", require)
    if like is not None:
        other, ref = like
        require(value.device == ref.device, ValueError,
                lambda: f"{op}: {name} is on {value.device} but {other} is on {ref.device}")


def _describe_shape(shape: Sequence[Dim]) -> str:
    """The expected shape as the messages write it: names, then the known sizes, e.g. '[N, C] = [5, C]'."""
    names = [dim[0] if isinstance(dim, tuple) else str(dim) for dim in shape]
    text = f"[{', '.join(names)}]"
    if any(isinstance(dim, tuple) for dim in shape):
        sizes = [str(dim[1]) if isinstance(dim, tuple) else str(dim) for dim in shape]
        text += f" = [{', '.join(sizes)}]"
    return text


def _dtype_name(dtype: torch.dtype) -> str:
    """'float32' for torch.float32."""
    return str(dtype).replace("torch.", "")


def _check_shape(op: str, name: str, value: Tensor, shape: Sequence[Dim], note: str, require) -> None:
    def message():
        return f"{op}: {name} must have shape {_describe_shape(shape)}{' ' + note if note else ''}, " \
               f"got {list(value.shape)}"

    require(value.dim() == len(shape), ValueError, message)
    for size, dim in zip(value.shape, shape):
        want = dim[1] if isinstance(dim, tuple) else dim
        if not isinstance(want, str):  # one check per dimension: a fake kernel must not combine symbolic sizes
            require(size == want, ValueError, message)


def _check_dtype(op: str, name: str, value: Tensor, dtypes: Tuple[torch.dtype, ...], source: str, require) -> None:
    names = [_dtype_name(d) for d in dtypes]
    allowed = names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"
    require(value.dtype in dtypes, TypeError, lambda: f"{op}: {name} must be {allowed}{source}, got {value.dtype}")


def _now(ok: bool, error: type, message: Callable[[], str]) -> None:
    if not ok:
        raise error(message())


def _deferred(ok, error: type, message: Callable[[], str]) -> None:
    torch._check_with(error, ok, message)
