"""Engine glue: the project Runner, its hooks (seeding, time budget, thread tuning, pictures), vis backends.

Safe checkpoint loading is installed by `import rgd3d_plugin` itself (`rgd3d_plugin.utils.checkpoint_loading`).
"""
from rgd3d_plugin.engine.budget_plan import TrainTimeBudgetHook
from rgd3d_plugin.engine.prediction_hook import PredictionPictureHook
from rgd3d_plugin.engine.runner import RGD3DRunner
from rgd3d_plugin.engine.seeding import EpochSeedHook
from rgd3d_plugin.engine.thread_tuning import AdaptiveThreadsHook
from rgd3d_plugin.engine.vis_backend import OptionalTensorboardVisBackend

__all__ = ["AdaptiveThreadsHook", "EpochSeedHook", "OptionalTensorboardVisBackend", "PredictionPictureHook",
           "RGD3DRunner", "TrainTimeBudgetHook"]
