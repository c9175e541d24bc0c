"""Everything this plugin changes in another library's behaviour, one module each, with its reason and its switch.

- `checkpoint_loader`: mmengine loads local checkpoints with the safe loader (`import rgd3d_plugin`;
  off: `RGD3D_NO_CHECKPOINT_LOADER=1`).
- `config_table`: mmengine's table of config-providing packages names this package, so that `rgd3d_plugin::`
  bases resolve (`import rgd3d_plugin`, or the start-up hook; off: `RGD3D_NO_CONFIG_TABLE=1`).
- `startup_hook`: the interpreter start-up hook of an installed package (`rgd3d_plugin_startup.pth`) makes that
  entry before anything is imported (off: `RGD3D_NO_STARTUP_HOOK=1`).
- `scopes`: inside this plugin's components, a part named `mmdet.<Type>` or `mmdet3d.<Type>` that this plugin
  registers too is built as this plugin's, with a logged note (`registry.build_nested`; off:
  `RGD3D_NO_SCOPE_SUBSTITUTION=1`).
- `switches`: the one rule of those switches' values.

docs/architecture.md ("What the plugin changes in other libraries") and the README list them for users.
Importing this package imports nothing.
"""
