"""Child registries of every mmengine root registry the Runner builds, in scope 'rgd3d_plugin'.

`locations` lets mmengine import the modules that register into each registry on first lookup,
so a config with `default_scope='rgd3d_plugin'` needs no explicit import.
"""
from mmengine import registry as root
from mmengine.registry import Registry

_SCOPE = "rgd3d_plugin"


def _child(name: str, parent: Registry, locations=()) -> Registry:
    return Registry(name, parent=parent, scope=_SCOPE, locations=list(locations))


RUNNERS = _child("runner", root.RUNNERS)
RUNNER_CONSTRUCTORS = _child("runner constructor", root.RUNNER_CONSTRUCTORS)
LOOPS = _child("loop", root.LOOPS)
HOOKS = _child("hook", root.HOOKS, ["rgd3d_plugin.engine"])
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
VISUALIZERS = _child("visualizer", root.VISUALIZERS, ["rgd3d_plugin.visualization"])
VISBACKENDS = _child("vis_backend", root.VISBACKENDS)
LOG_PROCESSORS = _child("log_processor", root.LOG_PROCESSORS)
INFERENCERS = _child("inferencer", root.INFERENCERS, ["rgd3d_plugin.apis"])
FUNCTIONS = _child("function", root.FUNCTIONS)
