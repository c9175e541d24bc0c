"""Adds `rgd3d_plugin` to mmengine's table of the packages that provide configs (`MODULE2PACKAGE`).

What: once `mmengine.config.utils` is imported (now, or later), `MODULE2PACKAGE['rgd3d_plugin']` names the module
`rgd3d_plugin/config_provider.py`, so that mmengine resolves a base written `rgd3d_plugin::rgd3d/rgd3d_vod.py`
to that module's folder, `.mim/configs/rgd3d/rgd3d_vod.py`. Two callers make the entry: `import rgd3d_plugin`
(`install`, as `rgd3d_plugin.config_provider`) and the interpreter start-up hook of an installed package
(startup_hook.py, as `rgd3d_plugin_startup.config_provider`); the first one wins, and an entry already in the
table is never replaced.

Why: mmengine 0.10 resolves `package::` bases only for the scopes of that table. The entry does not name the
package itself: mmengine asks pkg_resources first, which for a distribution's name answers
`<distribution location>/<name>`, site-packages for an editable install, where the package is not. It names a
module that is no distribution, whose importlib spec gives mmengine the package folder wherever it is installed.
mmengine's lookup still imports pkg_resources, whatever the table says: `setuptools<81` (pyproject.toml).

Off: `RGD3D_NO_CONFIG_TABLE=1`, for both callers (`RGD3D_NO_STARTUP_HOOK=1` stops the start-up hook alone).
mmengine then refuses the prefix ("mmengine does not support to load rgd3d_plugin config"): name our configs by
their path instead.

Imports nothing: the start-up hook loads this file by path.
"""
SWITCH = "RGD3D_NO_CONFIG_TABLE"
SCOPE = "rgd3d_plugin"
CONFIG_UTILS = "mmengine.config.utils"
PROVIDER = "rgd3d_plugin.config_provider"  # the module's name when the package is imported


def add_entry(config_utils, provider: str) -> None:
    """Names `provider` as the package of the scope `rgd3d_plugin`, unless the table has an entry for it already.

    Args:
        config_utils: the module `mmengine.config.utils`.
        provider: the name under which `rgd3d_plugin/config_provider.py` is (or would be) imported.
    """
    config_utils.MODULE2PACKAGE.setdefault(SCOPE, provider)


def install() -> None:
    """`import rgd3d_plugin`'s entry: made once mmengine's config utilities are imported, unless switched off."""
    # Imported here: the start-up hook loads this file by path, where the package must not be imported.
    from rgd3d_plugin.integration.switches import switched_off
    from rgd3d_plugin.runtime.import_hooks import call_after_import

    if not switched_off(SWITCH):
        call_after_import(CONFIG_UTILS, _add_package_entry)


def _add_package_entry(config_utils) -> None:
    add_entry(config_utils, PROVIDER)
