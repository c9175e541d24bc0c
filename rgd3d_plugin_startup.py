"""The interpreter start-up hook's entry point: `rgd3d_plugin_startup.pth` imports this module at every start-up.

A thin file beside the package folder (site-packages for a wheel, the repository root for an editable install), so
that the `.pth` imports something outside the package's `__init__`, and it serves the package of its own
distribution. What the hook changes, why, and how it stays cheap: `rgd3d_plugin/integration/startup_hook.py`,
which this file loads by path. `RGD3D_NO_STARTUP_HOOK=1` switches it off; a failure here never breaks start-up,
it warns once.
"""
import os

OPT_OUT_VARIABLE = "RGD3D_NO_STARTUP_HOOK"
PACKAGE_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "rgd3d_plugin")


def load_by_path(name: str, relative_path: str):
    """Executes the package's file `relative_path` (e.g. 'runtime/import_hooks.py') as the module
    `rgd3d_plugin_startup.<name>`, registered in sys.modules under that name; a second call returns that module."""
    import sys
    from importlib.machinery import ModuleSpec, SourceFileLoader  # importlib.util would cost ~8 ms in a bare venv

    full_name = f"{__name__}.{name}"
    if full_name in sys.modules:
        return sys.modules[full_name]
    path = os.path.join(PACKAGE_DIR, *relative_path.split("/"))
    loader = SourceFileLoader(full_name, path)
    module = type(sys)(full_name)  # a new module object (the type of any module; `types` is not loaded at start-up)
    module.__spec__ = ModuleSpec(full_name, loader, origin=path)
    module.__spec__.has_location = True  # origin is a file: __file__, and what mmengine reads the folder from
    module.__file__, module.__loader__ = path, loader
    sys.modules[full_name] = module
    try:
        loader.exec_module(module)
    except BaseException:
        del sys.modules[full_name]  # as importlib does: no half-run module left behind
        raise
    return module


def _run() -> None:
    if not load_by_path("switches", "integration/switches.py").switched_off(OPT_OUT_VARIABLE):
        load_by_path("startup_hook", "integration/startup_hook.py").install(load_by_path)


try:
    _run()
except Exception as err:  # noqa: BLE001  (start-up must go on)
    import warnings

    warnings.warn(f"rgd3d_plugin's start-up hook could not run ({err!r}); `rgd3d_plugin::` config bases "
                  f"need `import rgd3d_plugin` first in this process. {OPT_OUT_VARIABLE}=1 silences this.",
                  RuntimeWarning, stacklevel=1)
