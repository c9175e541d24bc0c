"""The one rule of the switches that turn off what this plugin changes in other libraries (`RGD3D_NO_*`).

Imports only `os` (loaded at every interpreter start-up): the start-up hook loads this file by path too.
"""
import os

_ON, _OFF = ("", "0"), ("1",)


def switched_off(variable: str) -> bool:
    """Whether the environment variable `variable` turns its change off: `1` turns it off, unset, empty or `0`
    leaves it on.

    Args:
        variable: the switch's name, e.g. 'RGD3D_NO_CHECKPOINT_LOADER'.

    Raises:
        ValueError: for any other value, naming the variable and the value.
    """
    value = os.environ.get(variable, "").strip()
    if value not in _ON + _OFF:
        raise ValueError(f"{variable}={os.environ[variable]!r}: expected 1 (off) or 0 (on)")
    return value in _OFF
