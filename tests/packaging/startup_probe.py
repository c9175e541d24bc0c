"""Reads a config in a fresh interpreter that imports only mmengine, as mmdet3d's tools/train.py does first.

Run by the packaging tests as `python startup_probe.py USER_CONFIG REFERENCE_CONFIG` from a folder outside the
repository. Prints one line, `RESULT <json>`: the modules of ours and the heavy libraries loaded at start-up,
after `import mmengine.config` and after reading the user config; the files the modules of ours loaded at
start-up came from; mmengine's table entry for `rgd3d_plugin`; the user config read (or mmengine's error), then
the reference config read by path.
"""
import sys

WATCHED = ("rgd3d_plugin", "rgd3d_plugin_startup", "torch", "mmengine", "numpy")


def loaded() -> list:
    """Every loaded module of ours, and the watched libraries by their top-level name."""
    return sorted(name for name in sys.modules if name.split(".")[0] in WATCHED
                  and (name.startswith("rgd3d_plugin") or "." not in name))


at_start_up = loaded()
files = {name: sys.modules[name].__file__ for name in at_start_up if name.startswith("rgd3d_plugin")}
import json  # noqa: E402  (after the start-up snapshot: nothing but the interpreter's own start-up in it)

import mmengine.config.utils  # noqa: E402
from mmengine.config import Config  # noqa: E402

after_mmengine = loaded()
entry = mmengine.config.utils.MODULE2PACKAGE.get("rgd3d_plugin")
try:
    user, error = Config.fromfile(sys.argv[1]).to_dict(), None
except AssertionError as err:  # mmengine's "does not support to load ... config"
    user, error = None, str(err)
after_read = loaded()
reference = Config.fromfile(sys.argv[2]).to_dict()
print("RESULT " + json.dumps(dict(at_start_up=at_start_up, after_mmengine=after_mmengine, after_read=after_read,
                                  files=files, entry=entry, user=user, error=error, reference=reference),
                             default=str))
