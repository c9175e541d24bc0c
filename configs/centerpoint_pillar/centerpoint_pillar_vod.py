# CenterPoint-Pillar baseline on vod, trained with the RadarGaussianDet3D schedule and data pipeline.
# The model base brings its dataset base (configs/_base_/datasets/vod.py).
_base_ = ['../_base_/models/centerpoint_pillar_vod.py', '../_base_/schedules/rgd3d_24e.py',
          '../_base_/default_runtime.py']
default_hooks = dict(checkpoint=dict(type='CheckpointHook', interval=1, save_best='vod/entire_area/mAP_3d',
                                     rule='greater'))
