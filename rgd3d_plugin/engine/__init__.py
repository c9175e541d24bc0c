"""Engine glue: the project Runner (`engine.runner`) and its hooks (`engine.hooks`), nothing else.

Safe checkpoint loading is installed by `import rgd3d_plugin` itself (`rgd3d_plugin.runtime.checkpoint_loading`);
the vis backend lives in `rgd3d_plugin.visualization.vis_backend`, timing in `rgd3d_plugin.profiling`.
"""
from rgd3d_plugin.engine.hooks import AdaptiveThreadsHook, EpochSeedHook, PredictionPictureHook, TrainTimeBudgetHook
from rgd3d_plugin.engine.runner import RGD3DRunner

__all__ = ["AdaptiveThreadsHook", "EpochSeedHook", "PredictionPictureHook", "RGD3DRunner", "TrainTimeBudgetHook"]
