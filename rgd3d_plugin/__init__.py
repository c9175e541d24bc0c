"""RadarGaussianDet3D as an mmengine plugin.

Modules register lazily through `rgd3d_plugin.registry` (scope 'rgd3d_plugin'); importing this
package imports neither torch, mmengine, the models nor the compiled op library. It does one thing:
once mmengine's checkpoint module is imported (now, or later), mmengine loads local checkpoints with
`weights_only=True` and the allow-list of `rgd3d_plugin.runtime.checkpoint_loading`, so that
`custom_imports=dict(imports=['rgd3d_plugin'])` alone lets any mmengine or mmdet3d Runner resume and
`load_from` on torch >= 2.6. It also names the package in mmengine's table of packages that provide
configs (`mmengine.config.utils.MODULE2PACKAGE`, which mmengine checks before it resolves a base written
`rgd3d_plugin::rgd3d/rgd3d_vod.py`; `rgd3d_plugin.config_provider` makes that work from an editable install
as from a wheel), unless the interpreter start-up hook of an installed package (`rgd3d_plugin_startup.py`)
already did. Without mmengine nothing is installed, and the package still imports.
"""
import warnings

from rgd3d_plugin.config_provider import provide_configs
from rgd3d_plugin.runtime.import_hooks import call_after_import

__version__ = "0.1.0"


def _install_safe_checkpoint_loader(_checkpoint_module) -> None:
    # Runs inside mmengine's own import: an error here must not break it, only be reported.
    try:
        from rgd3d_plugin.runtime.checkpoint_loading import install_checkpoint_loader

        install_checkpoint_loader()
    except Exception as err:  # noqa: BLE001
        warnings.warn(f"rgd3d_plugin could not install its safe checkpoint loader into mmengine: {err!r}",
                      RuntimeWarning, stacklevel=2)


call_after_import("mmengine.runner.checkpoint", _install_safe_checkpoint_loader)
call_after_import("mmengine.config.utils", provide_configs)
