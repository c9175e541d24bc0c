# Runtime shared by every config: scope, runner, hooks, logging (ref §21, §22: checkpoint every epoch,
# text + TensorBoard logs).
default_scope = 'rgd3d_plugin'
# Applies the torch >= 2.6 checkpoint-loading fix and registers the Runner, hooks and vis backends.
custom_imports = dict(imports=['rgd3d_plugin.engine'], allow_failed_imports=False)
# Crash-safe checkpoints, robust --resume, CPU (gloo) distributed training;
# see rgd3d_plugin/engine/runner/rgd3d_runner.py.
# Named with its scope: a tool that builds the runner from mmengine's root registry before any default scope
# is set (mmdet3d's tools/train.py) finds it there, and the scope's registry imports the runner's package.
runner_type = 'rgd3d_plugin.RGD3DRunner'

default_hooks = dict(
    timer=dict(type='IterTimerHook'),
    logger=dict(type='LoggerHook', interval=50),
    param_scheduler=dict(type='ParamSchedulerHook'),
    checkpoint=dict(type='CheckpointHook', interval=1),
    sampler_seed=dict(type='DistSamplerSeedHook'),
)

# Every hook of a run is named here or in the config (RGD3DRunner adds none). EpochSeedHook makes epoch e's
# random state a function of (seed, e), so --resume repeats an uninterrupted run; AdaptiveThreadsHook picks the
# fastest thread count of CPU training (idle where the count is fixed, the run deterministic, or CUDA trains).
# A config that sets custom_hooks replaces this list: keep these two in it.
custom_hooks = [dict(type='EpochSeedHook'), dict(type='AdaptiveThreadsHook')]

env_cfg = dict(
    cudnn_benchmark=False,
    mp_cfg=dict(mp_start_method='fork', opencv_num_threads=0),
    # nccl on GPUs; RGD3DRunner switches to gloo when there is no CUDA.
    dist_cfg=dict(backend='nccl'),
)

# Text log (LoggerHook) + scalars.json (LocalVisBackend) + TensorBoard when the package is installed.
vis_backends = [dict(type='LocalVisBackend'), dict(type='OptionalTensorboardVisBackend')]
visualizer = dict(type='Visualizer', vis_backends=vis_backends)
# Logs the learning rate and every entry of the loss dict (each loss term) at each interval.
log_processor = dict(type='LogProcessor', window_size=50, by_epoch=True)
log_level = 'INFO'

load_from = None
resume = False
