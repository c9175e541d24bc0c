"""Inside this plugin's components, a part named with mmdet's or mmdet3d's scope is built as this plugin's own
class where the plugin registers that name too, with a logged note.

What: `registry.build_nested` builds the parts of our components (a head's losses and box coder, a detector's
encoder, scatter, backbone, neck and head) in the scope `rgd3d_plugin`, whatever the default scope of the Runner
is. A part whose `type` is written `mmdet.<Type>` or `mmdet3d.<Type>`, where this plugin registers `<Type>` in the
same registry, is built as this plugin's class, and one note per (requested, built) pair, naming both classes,
is logged through mmengine's current logger. Any other scoped name is honoured as written (`mmdet.SmoothL1Loss`,
which this plugin does not register, is mmdet's). A type that none of the scopes tried provides is an error
naming the config key, the type and the scopes tried. mmengine would instead build the named scope's class, or
fail with a KeyError naming neither the key nor why where that scope is not installed.

Why: mmdet3d's configs, from which ours and our users' derive, name mmdet's losses `mmdet.GaussianFocalLoss`,
`mmdet.L1Loss`. Our components are written against their parts' contracts (arguments checked by name, nothing
silently ignored, the same numbers as mmdet's: tests/interop/test_parity_modules.py), and the project's own
environment has no mmdet at all, where honouring the scope could only fail. docs/drop_in.md ("Scopes inside our
components") states the rule for users.

Off: `RGD3D_NO_SCOPE_SUBSTITUTION=1` (read at every build): every scope is honoured as written, mmengine's rule.
"""
import importlib.util
import logging
from typing import Optional, Tuple

from mmengine.logging import print_log
from mmengine.registry import Registry

from rgd3d_plugin.integration.switches import switched_off

SWITCH = "RGD3D_NO_SCOPE_SUBSTITUTION"
SCOPE = "rgd3d_plugin"
# The scopes whose names, inside our components, mean "the component this plugin re-implements".
REIMPLEMENTED_SCOPES = ("mmdet", "mmdet3d")

_noted = set()  # (requested type, built class) pairs already logged in this process


def _split(cfg_type: str) -> Tuple[Optional[str], str]:
    """`mmdet.GaussianFocalLoss` -> ('mmdet', 'GaussianFocalLoss'); no scope -> (None, name). mmengine's split."""
    scope, dot, name = cfg_type.partition(".")
    return (scope, name) if dot else (None, cfg_type)


def _qualified(cls) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _registered(registry: Registry, scope: str, name: str):
    """The class `scope` registers as `name` in the registry beside `registry`, if that scope's registry is already
    imported (looked up without importing anything), else None."""
    child = registry.root.children.get(scope)
    return None if child is None else child.module_dict.get(name)


def _note_substitution(key: str, cfg_type: str, built, registry: Registry) -> None:
    if (cfg_type, built) in _noted:
        return
    _noted.add((cfg_type, built))
    scope, name = _split(cfg_type)
    theirs = _registered(registry, scope, name)
    requested = f"`{cfg_type}` ({_qualified(theirs)})" if theirs is not None else f"`{cfg_type}`"
    print_log(f"rgd3d_plugin: {key} names {requested}; this plugin's part builds its own `{_qualified(built)}` "
              f"there, which it calls with its own signatures (docs/drop_in.md, \"Scopes inside our components\"; "
              f"{SWITCH}=1 builds the named class instead)", logger="current", level=logging.INFO)


def _lookup(registry: Registry, cfg_type: str):
    """The class mmengine's lookup gives for `cfg_type` from this plugin's registry, or None (mmengine answers a
    name that nothing provides with None or a RuntimeError, and logs a scope it could not import at debug level)."""
    try:
        return registry.get(cfg_type)
    except RuntimeError:
        return None


def _installed(package: str) -> bool:
    try:
        return bool(package) and importlib.util.find_spec(package) is not None
    except (ImportError, ValueError):
        return False


def _scopes_tried(registry: Registry, scope: Optional[str], substitutes: bool) -> str:
    if scope is None:  # our registry, then its parents (mmengine's root)
        scopes, parent = [SCOPE], registry.parent
        while parent is not None:
            scopes.append(parent.scope)
            parent = parent.parent
        return ", ".join(scopes)
    tried = [SCOPE, scope] if substitutes and scope != SCOPE else [scope]
    return ", ".join(tried) + ("" if scope == SCOPE or _installed(scope) else f" ({scope} is not installed)")


def nested_type(registry: Registry, cfg_type, key: str):
    """The `type` to build, in this plugin's scope, for a part of one of this plugin's components.

    Args:
        registry: one of `rgd3d_plugin.registry`'s registries (MODELS, TASK_UTILS, ...).
        cfg_type: the part config's `type`: a name, with or without a scope, or a class.
        key: where the part sits in its component's config, for messages (e.g. `loss_cls`).

    Returns:
        `cfg_type`, or the unscoped name where this plugin's class is built instead of the named scope's.

    Raises:
        ValueError: if no scope tried provides the type; the message names the key, the type and the scopes.
    """
    if not isinstance(cfg_type, str):
        return cfg_type  # a class given directly: built as it is
    registry.import_from_location()
    scope, name = _split(cfg_type)
    substitutes = scope in REIMPLEMENTED_SCOPES and not switched_off(SWITCH)
    if substitutes and name in registry.module_dict:
        _note_substitution(key, cfg_type, registry.module_dict[name], registry)
        return name
    if _lookup(registry, cfg_type) is None:
        raise ValueError(f"{key}: no scope tried provides the type {cfg_type!r} in the {registry.name} registry "
                         f"(scopes tried: {_scopes_tried(registry, scope, substitutes)})")
    return cfg_type
