"""Interpreter start-up hook: `rgd3d_plugin::` config bases resolve in a process that imported nothing of ours.

mmengine checks the scope of a base written `rgd3d_plugin::rgd3d/rgd3d_vod.py` against
`mmengine.config.utils.MODULE2PACKAGE` before a config's `custom_imports` run, and mmdet3d's `tools/train.py`
reads the config first: the table must name this package before anything of it is imported.
`rgd3d_plugin_startup.pth`, which a wheel and an editable install put into site-packages (setup.py), imports
this module at every start-up of the environment's interpreter.

It stays cheap and leaves the package alone: it loads two of the package's files by path, not through the
package, whose `__init__` would install the safe checkpoint loader into every mmengine process (that stays
opt-in: it happens when something imports `rgd3d_plugin`). `runtime/import_hooks.py` and `config_provider.py`
import nothing beyond the standard library's start-up modules; the logic is theirs, this module only wires
them: `config_provider.provide_configs` runs once `mmengine.config.utils` is imported, if ever.

This module sits beside the package folder in both installs (site-packages for a wheel, the repository root
for an editable install), so it serves the package of its own distribution. Set RGD3D_NO_STARTUP_HOOK=1 to
switch it off; a failure here never breaks start-up, it warns once.
"""
import os

OPT_OUT_VARIABLE = "RGD3D_NO_STARTUP_HOOK"


def _load_by_path(name: str, path: str):
    """Executes the file at `path` as module `name`, registered in sys.modules under that name."""
    import sys
    from importlib.machinery import ModuleSpec, SourceFileLoader  # importlib.util would cost ~8 ms in a bare venv

    loader = SourceFileLoader(name, path)
    module = type(sys)(name)  # a new module object (the type of any module; `types` is not loaded at start-up)
    module.__spec__ = ModuleSpec(name, loader, origin=path)
    module.__spec__.has_location = True  # origin is a file: __file__, and what mmengine reads the folder from
    module.__file__, module.__loader__ = path, loader
    sys.modules[name] = module
    loader.exec_module(module)
    return module


def install() -> None:
    """Arranges that mmengine's table of config-providing packages names `rgd3d_plugin` once it is imported.

    The config provider is registered as `rgd3d_plugin_startup.config_provider`: the name the table then
    holds, whose spec (sys.modules) gives mmengine the package folder without importing the package.
    """
    package = os.path.join(os.path.dirname(os.path.abspath(__file__)), "rgd3d_plugin")
    hooks = _load_by_path(f"{__name__}.import_hooks", os.path.join(package, "runtime", "import_hooks.py"))
    provider = _load_by_path(f"{__name__}.config_provider", os.path.join(package, "config_provider.py"))
    hooks.call_after_import("mmengine.config.utils", provider.provide_configs)


if os.environ.get(OPT_OUT_VARIABLE, "") in ("", "0"):
    try:
        install()
    except Exception as err:  # noqa: BLE001  (start-up must go on)
        import warnings

        warnings.warn(f"rgd3d_plugin's start-up hook could not run ({err!r}); `rgd3d_plugin::` config bases "
                      f"need `import rgd3d_plugin` first in this process. {OPT_OUT_VARIABLE}=1 silences this.",
                      RuntimeWarning, stacklevel=1)
