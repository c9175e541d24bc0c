"""mmengine's entry point for this package: `register_all_modules`, where mmengine looks for it
(`<scope>.utils`). It is the top of the package (it imports every room that registers something); the
helpers the rooms share live in the bottom layer, `rgd3d_plugin.runtime`.
"""


def register_all_modules(init_default_scope: bool = True) -> None:
    """Imports every registry location of `rgd3d_plugin.registry` (all that registers something): OpenMMLab's
    convention for a package named in mmengine's MODULE2PACKAGE, which mmengine calls for a registry of ours
    that has no location.

    Args:
        init_default_scope: also make 'rgd3d_plugin' the default scope.
    """
    import rgd3d_plugin.apis  # noqa: F401
    import rgd3d_plugin.datasets  # noqa: F401
    import rgd3d_plugin.datasets.transforms  # noqa: F401
    import rgd3d_plugin.engine  # noqa: F401
    import rgd3d_plugin.evaluation  # noqa: F401
    import rgd3d_plugin.models  # noqa: F401
    import rgd3d_plugin.visualization.vis_backend  # noqa: F401
    if init_default_scope:
        from mmengine.registry import init_default_scope as set_scope

        set_scope("rgd3d_plugin")
