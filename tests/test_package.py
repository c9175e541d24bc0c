"""The package imports without the compiled library, and the registry lives in its own scope."""
import subprocess
import sys

from rgd3d_plugin import registry


def test_registry_scope_and_parent():
    from mmengine.registry import MODELS as ROOT_MODELS
    assert registry.MODELS.scope == "rgd3d_plugin"
    assert registry.MODELS.parent is ROOT_MODELS
    assert registry.METRICS.parent.name == "metric"


def test_import_without_compiled_library():
    # Block `rgd3d_plugin._C` and check that the package, the registry and build_info still work.
    code = (
        "import sys, importlib.abc\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path, target=None):\n"
        "        if name == 'rgd3d_plugin._C': raise ImportError('blocked for the test')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import rgd3d_plugin, rgd3d_plugin.registry, rgd3d_plugin.ops as ops\n"
        "info = ops.build_info()\n"
        "assert info['compiled'] is False and 'blocked' in info['error'], info\n"
        "from rgd3d_plugin.ops import require_backend\n"
        "try:\n"
        "    require_backend('cpu', 'my_op')\n"
        "except RuntimeError as e:\n"
        "    assert 'pip install -e .' in str(e) and 'my_op' in str(e)\n"
        "else:\n"
        "    raise AssertionError('no error')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_build_info_reports_versions():
    import torch

    from rgd3d_plugin.ops import build_info
    info = build_info()
    assert info["compiled"], info
    assert info["cpu"] is True
    assert torch.__version__.startswith(info["built_with_torch"])


def test_import_is_cheap_and_works_without_mmengine():
    # Block mmengine (as in a deploy runtime that lacks it): the package, its ops and the thread policy
    # still import, and importing the package alone loads neither torch nor mmengine.
    code = (
        "import sys, importlib.abc\n"
        "import rgd3d_plugin\n"
        "assert 'torch' not in sys.modules and 'mmengine' not in sys.modules, sorted(sys.modules)\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path, target=None):\n"
        "        if name.split('.')[0] == 'mmengine': raise ImportError('mmengine blocked for the test')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import rgd3d_plugin.ops as ops, rgd3d_plugin.runtime.threads\n"
        "assert ops.build_info()['compiled']\n"
        "try:\n"
        "    import mmengine.runner\n"
        "except ImportError as e:\n"
        "    assert 'blocked' in str(e)\n"
        "else:\n"
        "    raise AssertionError('mmengine was not blocked')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
