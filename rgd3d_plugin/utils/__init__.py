"""Helpers shared by the package, the tools and the tests: the shared data folder, the OpenMP thread
policy, safe checkpoint loading and a post-import hook.

This package imports nothing at import time; `threads`, `shared_data` and `import_hooks` import neither
torch nor mmengine, so the tools can use them before torch is loaded.
"""


def register_all_modules(init_default_scope: bool = True) -> None:
    """Imports every module that registers something, OpenMMLab's convention for a package named in
    mmengine's MODULE2PACKAGE: mmengine calls it for a registry of ours that has no lazy location.

    Args:
        init_default_scope: also make 'rgd3d_plugin' the default scope.
    """
    import rgd3d_plugin.datasets  # noqa: F401
    import rgd3d_plugin.datasets.transforms  # noqa: F401
    import rgd3d_plugin.engine  # noqa: F401
    import rgd3d_plugin.evaluation  # noqa: F401
    import rgd3d_plugin.models  # noqa: F401
    import rgd3d_plugin.visualization  # noqa: F401
    if init_default_scope:
        from mmengine.registry import init_default_scope as set_scope

        set_scope("rgd3d_plugin")
