# The CPU demo (tools/demo.py): configs/rgd3d/rgd3d_vod.py shrunk to train in minutes on 2 CPU cores.
# Same architecture, losses and decoding as the paper's VoD model (docs/reference-implementation.md); what
# differs, and why (about 1/10 of the compute per frame):
# - BEV pixels of 0.4 m instead of 0.16 m (a 128 x 128 splat, head cells of 0.8 m);
# - 32 Gaussian feature channels instead of 64; SECOND [32, 48, 64] with one block per stage instead of
#   [64, 128, 256] with [3, 5, 5]; FPN 3 x 16; projection to 32; head convs 16 channels;
# - the working initialisation (heatmap prior -2.19, small-normal head convs) and the BGL in metres, not the
#   authors' no-op init and cell-unit BGL (ref §20, §18), which slow a short training down;
# - a short schedule at 10x the learning rate, no validation during training (tools/demo.py evaluates with
#   tools/test.py); tools/demo.py sets epochs, frames and a wall-clock budget.
_base_ = ['../rgd3d/rgd3d_vod.py']

voxel_size = [0.4, 0.4, 5]
grid_size = [128, 128, 1]
feat = 32

model = dict(
    authors_init=False,
    pts_voxel_encoder=dict(out_channels=feat),
    pts_middle_encoder=dict(in_channels=feat, output_shape=[grid_size[1], grid_size[0]]),
    pts_backbone=dict(in_channels=feat, out_channels=[32, 48, 64], layer_nums=[1, 1, 1]),
    pts_neck=dict(in_channels=[32, 48, 64], out_channels=[16, 16, 16]),
    pts_bev_proj=dict(in_channels=48, out_channels=32),
    pts_bbox_head=dict(
        in_channels=32, share_conv_channel=16,
        separate_head=dict(head_conv=16, init_cfg=dict(type='Normal', layer='Conv2d', std=0.01)),
        bbox_coder=dict(voxel_size=voxel_size[:2]), bgl_xy_in_cells=False),
    train_cfg=dict(pts=dict(grid_size=grid_size, voxel_size=voxel_size)))

max_epochs = 12
lr = 2e-3
train_dataloader = dict(batch_size=4)
train_cfg = dict(max_epochs=max_epochs)
val_dataloader = None
val_cfg = None
val_evaluator = None
optim_wrapper = dict(optimizer=dict(lr=lr))
param_scheduler = [
    dict(type='LinearLR', start_factor=1.0 / 3, by_epoch=False, begin=0, end=50),
    dict(type='CosineAnnealingLR', T_max=max_epochs, eta_min=lr * 1e-3, by_epoch=True, begin=0, end=max_epochs,
         convert_to_iter_based=True),  # per iteration: TrainTimeBudgetHook fits it to the planned iterations
]
# tools/demo.py sets max_seconds to its training budget (custom_hooks.0); the other two are the runtime's.
custom_hooks = [dict(type='TrainTimeBudgetHook', max_seconds=3600), dict(type='EpochSeedHook'),
                dict(type='AdaptiveThreadsHook')]
default_hooks = dict(logger=dict(interval=10),
                     checkpoint=dict(type='CheckpointHook', interval=1, max_keep_ckpts=2, save_best=None))
log_processor = dict(window_size=10)
