"""Constructor arguments that exist for mmdet3d's vocabulary only: accepted at their do-nothing value."""
from typing import Any, Mapping


def _same(a: Any, b: Any) -> bool:
    """Equality that treats lists and tuples alike, recursively (configs turn tuples into lists)."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, bool) or isinstance(b, bool):  # True == 1, but True is not an int setting
        return type(a) is type(b) and a == b
    return a == b


def require_default(owner: str, name: str, value: Any, default: Any, why: str = "") -> None:
    """Raises unless `value` equals `default`.

    Args:
        owner: the component, e.g. 'SECOND'.
        name: the argument.
        value: what the config gave.
        default: the only accepted value (mmdet3d's default, which this plugin implements).
        why: an optional hint appended to the message.

    Raises:
        ValueError: naming the owner, the argument, the value and the accepted one.
    """
    if not _same(value, default):
        hint = f"; {why}" if why else ""
        raise ValueError(f"{owner}: {name}={value!r} is not supported, only {default!r}{hint}")
