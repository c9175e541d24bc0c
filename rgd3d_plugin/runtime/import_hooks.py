"""Runs a function right after a given module has been imported, without importing it ourselves.

The changes `rgd3d_plugin/integration/` makes to mmengine must happen when mmengine's modules load, yet
`import rgd3d_plugin` must stay cheap and work where mmengine is absent: e.g. the checkpoint loader is installed
when mmengine's checkpoint module is first imported (or at once, if it already is). A one-shot finder at the
front of `sys.meta_path` wraps that module's loader (the finder and loader protocols of importlib: `find_spec`,
`create_module`, `exec_module`).

The interpreter start-up hook (`rgd3d_plugin/integration/startup_hook.py`) loads this module too, so that it
imports only what start-up has loaded already: no typing or collections.abc (hence callbacks without a type
hint), and importlib.util (~8 ms in a bare venv) only once a finder fires.
"""
import sys


class _RunAfterLoader:
    """Executes the module with its own loader, then calls `callback(module)`."""

    def __init__(self, loader, callback) -> None:
        self._loader = loader
        self._callback = callback

    def create_module(self, module_spec):
        return self._loader.create_module(module_spec)

    def exec_module(self, module) -> None:
        self._loader.exec_module(module)
        self._callback(module)

    def __getattr__(self, name):  # get_source, is_package, ... of the wrapped loader
        return getattr(self._loader, name)


class _AfterImportFinder:
    """Finds `name` with the other finders and wraps its loader; removes itself on first use."""

    def __init__(self, name: str, callback) -> None:
        self.name = name
        self._callback = callback

    def find_spec(self, fullname, path=None, target=None):
        if fullname != self.name:
            return None
        sys.meta_path.remove(self)
        import importlib.util

        module_spec = importlib.util.find_spec(fullname)
        if module_spec is not None and module_spec.loader is not None:
            module_spec.loader = _RunAfterLoader(module_spec.loader, self._callback)
        return module_spec


def call_after_import(name: str, callback) -> None:
    """Calls `callback(module)` once `name` is imported: now if it already is, else right after its import.

    A second registration for a name that is still awaited is ignored (the first callback runs).

    Args:
        name: the full module name, e.g. 'mmengine.runner.checkpoint'.
        callback: called with the imported module.
    """
    module = sys.modules.get(name)
    if module is not None:
        callback(module)
        return
    if not any(isinstance(f, _AfterImportFinder) and f.name == name for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterImportFinder(name, callback))
