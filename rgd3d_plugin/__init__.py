"""RadarGaussianDet3D as an mmengine plugin.

Modules register lazily through `rgd3d_plugin.registry` (scope 'rgd3d_plugin'); importing this package imports
neither torch, mmengine, the models nor the compiled op library. What it changes in mmengine, once mmengine's
modules are imported (now, or later), each with its reason and its switch in `rgd3d_plugin/integration/`:

- `integration/checkpoint_loader.py`: mmengine loads local checkpoints with the safe loader of
  `runtime/checkpoint_loading.py` (`weights_only=True` with an allow-list), so that
  `custom_imports=dict(imports=['rgd3d_plugin'])` alone lets any mmengine or mmdet3d Runner resume and
  `load_from` on torch >= 2.6 (off: `RGD3D_NO_CHECKPOINT_LOADER=1`);
- `integration/config_table.py`: mmengine's table of config-providing packages names this package, so that
  bases written `rgd3d_plugin::rgd3d/rgd3d_vod.py` resolve, unless the start-up hook of an installed package
  already did (off: `RGD3D_NO_CONFIG_TABLE=1`).

Without mmengine nothing is installed, and the package still imports.
"""
from rgd3d_plugin.integration import checkpoint_loader, config_table

__version__ = "0.1.0"

checkpoint_loader.install()
config_table.install()
