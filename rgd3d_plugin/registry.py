"""Child registries of every mmengine root registry the Runner builds, in scope 'rgd3d_plugin'.

`locations` names, for every registry this plugin registers into, the package whose import registers
into it: mmengine imports it on the registry's first lookup, so a config with `default_scope='rgd3d_plugin'`
needs no `custom_imports`. A registry nothing of ours registers into has none; mmengine's fallback for
it calls `rgd3d_plugin.utils.register_all_modules`.
"""
from typing import Optional

from mmengine import registry as root
from mmengine.registry import Registry

from rgd3d_plugin.integration.scopes import nested_type

_SCOPE = "rgd3d_plugin"


def _child(name: str, parent: Registry, locations=()) -> Registry:
    return Registry(name, parent=parent, scope=_SCOPE, locations=list(locations))


RUNNERS = _child("runner", root.RUNNERS, ["rgd3d_plugin.engine.runner"])
RUNNER_CONSTRUCTORS = _child("runner constructor", root.RUNNER_CONSTRUCTORS)
LOOPS = _child("loop", root.LOOPS)
HOOKS = _child("hook", root.HOOKS, ["rgd3d_plugin.engine.hooks"])
STRATEGIES = _child("strategy", root.STRATEGIES)
DATASETS = _child("dataset", root.DATASETS, ["rgd3d_plugin.datasets"])
DATA_SAMPLERS = _child("data sampler", root.DATA_SAMPLERS)
TRANSFORMS = _child("transform", root.TRANSFORMS, ["rgd3d_plugin.datasets.transforms"])
MODELS = _child("model", root.MODELS, ["rgd3d_plugin.models"])
MODEL_WRAPPERS = _child("model_wrapper", root.MODEL_WRAPPERS)
WEIGHT_INITIALIZERS = _child("weight initializer", root.WEIGHT_INITIALIZERS)
OPTIMIZERS = _child("optimizer", root.OPTIMIZERS)
OPTIM_WRAPPERS = _child("optim_wrapper", root.OPTIM_WRAPPERS)
OPTIM_WRAPPER_CONSTRUCTORS = _child("optimizer wrapper constructor", root.OPTIM_WRAPPER_CONSTRUCTORS)
PARAM_SCHEDULERS = _child("parameter scheduler", root.PARAM_SCHEDULERS)
METRICS = _child("metric", root.METRICS, ["rgd3d_plugin.evaluation"])
EVALUATOR = _child("evaluator", root.EVALUATOR)
TASK_UTILS = _child("task util", root.TASK_UTILS, ["rgd3d_plugin.models"])
VISUALIZERS = _child("visualizer", root.VISUALIZERS)
VISBACKENDS = _child("vis_backend", root.VISBACKENDS, ["rgd3d_plugin.visualization.vis_backend"])
LOG_PROCESSORS = _child("log_processor", root.LOG_PROCESSORS)
INFERENCERS = _child("inferencer", root.INFERENCERS, ["rgd3d_plugin.apis"])
FUNCTIONS = _child("function", root.FUNCTIONS)


def build_nested(registry: Registry, cfg: dict, key: Optional[str] = None):
    """Builds a part of one of this plugin's components in the plugin's scope.

    mmengine builds a config under the current default scope, so inside an mmdet3d Runner a nested
    `dict(type='SeparateHead')` would otherwise be mmdet3d's. Here a type without a scope is looked up in this
    plugin's registry (then mmengine's root); a type written `mmdet.<Type>` / `mmdet3d.<Type>` that this plugin
    registers is built as this plugin's, with a logged note, and any other scope, or an explicit `_scope_`, is
    honoured as written (the rule and its switch: `rgd3d_plugin/integration/scopes.py`).

    Args:
        registry: one of this module's registries (MODELS, TASK_UTILS, ...).
        cfg: the part's config (a dict with `type`).
        key: the part's key in its component's config (e.g. `loss_cls`), which the note and errors name.

    Returns:
        The built object.

    Raises:
        TypeError: if `cfg` is no dict with a `type`.
        ValueError: if no scope tried provides the type (the message names the key and the scopes tried).
    """
    key = key or f"a {registry.name} part"
    if not isinstance(cfg, dict) or "type" not in cfg:
        raise TypeError(f"{key} must be a dict with a 'type', got {cfg!r}")
    cfg = dict(cfg)
    if "_scope_" not in cfg:
        cfg["type"] = nested_type(registry, cfg["type"], key)
        cfg["_scope_"] = _SCOPE
    return registry.build(cfg)
