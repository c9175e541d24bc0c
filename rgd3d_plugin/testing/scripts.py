"""Importing a command-line script (tools/, dev/) as a module, so that tests can call its functions."""
import importlib.util
import pathlib
from types import ModuleType
from typing import Union


def load_script(path: Union[str, pathlib.Path], name: str = "") -> ModuleType:
    """The module of the Python file at `path`, executed once (its `__main__` block does not run).

    Args:
        path: the script, e.g. `<repo>/tools/create_data.py`.
        name: the module's name (default: the file's stem).

    Raises:
        FileNotFoundError: if `path` is not a file.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"script not found: {path}")
    loader_info = importlib.util.spec_from_file_location(name or path.stem, path)
    module = importlib.util.module_from_spec(loader_info)
    loader_info.loader.exec_module(module)
    return module
