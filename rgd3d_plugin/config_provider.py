"""Makes `rgd3d_plugin::<path>` config bases resolve, from an editable install as from a wheel.

mmengine resolves a base written `rgd3d_plugin::rgd3d/rgd3d_vod.py` in two steps: the scope must be a key of
`mmengine.config.utils.MODULE2PACKAGE`, and the folder `get_installed_path(MODULE2PACKAGE[scope])` must hold
`.mim/model-index.yml` and `.mim/configs/<path>`. `get_installed_path` asks pkg_resources first: for a
distribution name it answers `<distribution location>/<name>`, which for an editable install is site-packages,
where the package is not. So the table names this module instead, by the name it was loaded under: that is
no distribution, and mmengine falls back to importlib's spec of it, whose folder is this file's, the package
folder, wherever it is installed. The package folder holds `.mim/` (in the repository a link to `configs/`;
a wheel gets a copy, see setup.py).

Importing this module imports nothing. Two callers run `provide_configs` once mmengine's config utilities
are imported: the interpreter start-up hook (`rgd3d_plugin_startup.py`, which loads this file by path as
`rgd3d_plugin_startup.config_provider`, so that mmengine finds its spec in sys.modules and reads a base without
importing the package), and `rgd3d_plugin/__init__.py` (as `rgd3d_plugin.config_provider`, for a process
without the hook). The first one to run names the table's entry.
"""
SCOPE = "rgd3d_plugin"


def provide_configs(config_utils) -> None:
    """Names this package in mmengine's table of packages that provide configs, through this module's name.

    Args:
        config_utils: the module `mmengine.config.utils`.
    """
    config_utils.MODULE2PACKAGE.setdefault(SCOPE, __name__)
