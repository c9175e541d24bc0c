"""The project's hooks, one file each (`<name>_hook.py`); their registered names are what configs write."""
from rgd3d_plugin.engine.hooks.adaptive_threads_hook import AdaptiveThreadsHook
from rgd3d_plugin.engine.hooks.epoch_seed_hook import EpochSeedHook
from rgd3d_plugin.engine.hooks.prediction_picture_hook import PredictionPictureHook
from rgd3d_plugin.engine.hooks.train_time_budget_hook import TrainTimeBudgetHook

__all__ = ["AdaptiveThreadsHook", "EpochSeedHook", "PredictionPictureHook", "TrainTimeBudgetHook"]
