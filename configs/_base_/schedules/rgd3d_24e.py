# The authors' schedule, shared by both datasets (docs/reference-implementation.md §21):
# AdamW lr 2e-4, weight decay 0.01 on every parameter, gradient clip 35 (L2), 500-iteration linear warm-up
# from lr / 3, cosine annealing *by epoch* (constant within an epoch) to 1e-3 x lr, 24 epochs, batch 8
# (set by the dataset configs' train_dataloader).
lr = 2e-4
max_epochs = 24

optim_wrapper = dict(
    type='OptimWrapper',
    optimizer=dict(type='AdamW', lr=lr, weight_decay=0.01),
    clip_grad=dict(max_norm=35, norm_type=2))

param_scheduler = [
    # factor 1/3 + (2/3) it / 500 multiplies the epoch's cosine rate: mmcv's linear warm-up (ref §21).
    # mmengine's linear factor reaches 1 at iteration end - 1, hence 501 for mmcv's 500.
    dict(type='LinearLR', start_factor=1.0 / 3, by_epoch=False, begin=0, end=501),
    dict(type='CosineAnnealingLR', T_max=max_epochs, eta_min=lr * 1e-3, by_epoch=True, begin=0,
         end=max_epochs),
]

train_cfg = dict(type='EpochBasedTrainLoop', max_epochs=max_epochs, val_interval=1)
val_cfg = dict(type='ValLoop')
test_cfg = dict(type='TestLoop')
auto_scale_lr = dict(enable=False, base_batch_size=8)
# ref §23: the authors' train script seeds 0 by default and runs non-deterministically.
randomness = dict(seed=0, deterministic=False)
