# A toy run on the project runtime: 16 samples, batch 4 -> 4 iterations per epoch, 3 epochs.
_base_ = ['../../configs/_base_/default_runtime.py']
custom_imports = dict(imports=['rgd3d_plugin.engine', 'tests.toy.components'], allow_failed_imports=False)

model = dict(type='ToolsToyModel')
train_dataloader = dict(
    batch_size=4, num_workers=0, collate_fn=dict(type='pseudo_collate'),
    sampler=dict(type='DefaultSampler', shuffle=True), dataset=dict(type='ToolsToyDataset'))
val_dataloader = dict(
    batch_size=4, num_workers=0, collate_fn=dict(type='pseudo_collate'),
    sampler=dict(type='DefaultSampler', shuffle=False), dataset=dict(type='ToolsToyDataset', noise=0.0))
test_dataloader = val_dataloader
val_evaluator = dict(type='ToolsToyMetric')
test_evaluator = val_evaluator

train_cfg = dict(by_epoch=True, max_epochs=3, val_interval=1)
val_cfg = dict()
test_cfg = dict()
optim_wrapper = dict(optimizer=dict(type='AdamW', lr=1e-2, weight_decay=0.01), clip_grad=dict(max_norm=35))
param_scheduler = [
    dict(type='LinearLR', start_factor=1 / 3, by_epoch=False, begin=0, end=5),
    dict(type='CosineAnnealingLR', T_max=3, eta_min=1e-5, by_epoch=True, begin=0, end=3),
]
default_hooks = dict(logger=dict(interval=1))
custom_hooks = [dict(type='ToolsLossRecorderHook'), dict(type='EpochSeedHook'), dict(type='AdaptiveThreadsHook')]
