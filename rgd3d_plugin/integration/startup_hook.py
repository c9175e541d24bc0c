"""What the interpreter start-up hook does: the config-table entry of config_table.py, before anything is imported.

What: `rgd3d_plugin_startup.pth`, which a wheel and an editable install put into site-packages (setup.py,
build_backend/), imports `rgd3d_plugin_startup.py` at every start-up of that environment's interpreter; that
file loads this module and calls `install`, which arranges that `config_table.add_entry` runs once
`mmengine.config.utils` is imported, if ever. Nothing else: the process gets no other change of ours until it
imports the package.

Why: mmengine checks the scope of a base written `rgd3d_plugin::rgd3d/rgd3d_vod.py` against its table before a
config's `custom_imports` run, and mmdet3d's `tools/train.py` reads the config before it imports anything of
ours: the table must name this package before anything of it is imported.

How it stays cheap and leaves the package alone: every file it needs is loaded by path (by
`rgd3d_plugin_startup.load_by_path`, as `rgd3d_plugin_startup.<name>`), not through the package, whose `__init__`
would install the checkpoint loader into every mmengine process (that stays with `import rgd3d_plugin`). Those
files import only what start-up has loaded already, and this one imports nothing.

Off: `RGD3D_NO_STARTUP_HOOK=1` (then only switches.py is loaded), or `RGD3D_NO_CONFIG_TABLE=1`, which also stops
the entry of `import rgd3d_plugin`. A failure never breaks start-up: it warns once.
"""


def install(load_by_path) -> None:
    """Arranges the config-table entry of the scope `rgd3d_plugin`, naming `rgd3d_plugin_startup.config_provider`:
    the name whose spec (sys.modules) gives mmengine the package folder without importing the package.

    Args:
        load_by_path: `rgd3d_plugin_startup.load_by_path`, (name, path relative to the package folder) -> module.
    """
    switches = load_by_path("switches", "integration/switches.py")
    table = load_by_path("config_table", "integration/config_table.py")
    if switches.switched_off(table.SWITCH):
        return
    hooks = load_by_path("import_hooks", "runtime/import_hooks.py")
    provider = load_by_path("config_provider", "config_provider.py")
    hooks.call_after_import(table.CONFIG_UTILS, lambda config_utils: table.add_entry(config_utils, provider.__name__))
