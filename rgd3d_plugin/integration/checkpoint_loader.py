"""Changes mmengine's loader of local checkpoint files to `runtime.checkpoint_loading.load_from_local_safe`.

What: `import rgd3d_plugin` registers that function as mmengine's `CheckpointLoader` scheme for local paths (the
empty prefix), once `mmengine.runner.checkpoint` is imported, now or later. Every Runner of the process then
loads local checkpoints with it: resume, `load_from`, `load_checkpoint`; URLs and other prefixes stay mmengine's.

Why: torch >= 2.6 loads with `weights_only=True` by default, which refuses what mmengine itself writes into a
checkpoint, and mmengine 0.10's own loader passes nothing, so resume and `load_from` fail; passing
`weights_only=False` instead would let a crafted file run code. The safe loader allows exactly mmengine's and
numpy's types (runtime/checkpoint_loading.py). With only `custom_imports=dict(imports=['rgd3d_plugin'])`, any
mmengine or mmdet3d Runner resumes from and loads mmengine checkpoints on torch >= 2.6.

Off: `RGD3D_NO_CHECKPOINT_LOADER=1` when the package is imported leaves mmengine's loader as it is (on
torch >= 2.6 it then refuses mmengine's own checkpoints). To load a trusted file that needs more than the
allow-list, keep the loader and set `RGD3D_ALLOW_UNSAFE_CHECKPOINTS=1` instead.

Importing this module imports neither torch nor mmengine.
"""
import warnings

from rgd3d_plugin.integration.switches import switched_off
from rgd3d_plugin.runtime.import_hooks import call_after_import

SWITCH = "RGD3D_NO_CHECKPOINT_LOADER"
CHECKPOINT_MODULE = "mmengine.runner.checkpoint"


def install() -> None:
    """Installs the safe loader once mmengine's checkpoint module is imported (now if it already is), unless
    `RGD3D_NO_CHECKPOINT_LOADER=1`."""
    if not switched_off(SWITCH):
        call_after_import(CHECKPOINT_MODULE, register_safe_loader)


def register_safe_loader(checkpoint_module) -> None:
    """Makes `load_from_local_safe` the loader of local paths of `checkpoint_module.CheckpointLoader`.

    Runs inside mmengine's own import: an error here must not break that import, so it is reported as a warning.

    Args:
        checkpoint_module: the module `mmengine.runner.checkpoint`.
    """
    try:
        from rgd3d_plugin.runtime.checkpoint_loading import load_from_local_safe

        checkpoint_module.CheckpointLoader.register_scheme(prefixes="", loader=load_from_local_safe, force=True)
    except Exception as err:  # noqa: BLE001
        warnings.warn(f"rgd3d_plugin could not install its safe checkpoint loader into mmengine: {err!r} "
                      f"({SWITCH}=1 skips it)", RuntimeWarning, stacklevel=2)
