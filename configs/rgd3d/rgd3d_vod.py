# RadarGaussianDet3D, reproducing the authors' vod setup (docs/reference-implementation.md).
# The model base brings its dataset base (configs/_base_/datasets/vod.py).
_base_ = ['../_base_/models/rgd3d_vod.py', '../_base_/schedules/rgd3d_24e.py', '../_base_/default_runtime.py']
# ref §22: evaluate every epoch and keep the best checkpoint on the evaluation split, as the authors did
# (that split is also the reported one).
default_hooks = dict(checkpoint=dict(type='CheckpointHook', interval=1, save_best='vod/entire_area/mAP_3d',
                                     rule='greater'))
