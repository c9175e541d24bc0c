"""The module that mmengine's table of config-providing packages names for the scope `rgd3d_plugin`.

mmengine reads `rgd3d_plugin::<path>` bases from `<this module's folder>/.mim/configs/<path>`: the package folder,
which holds `.mim/` (in the repository a link to `configs/`; a wheel gets a copy, see setup.py). This module holds
nothing and imports nothing; the table entry itself, and why it names this module rather than the package, is
`rgd3d_plugin/integration/config_table.py`.
"""
