# Paper Table 4 (f), vod: the CenterPoint-Pillar baseline + BGL, with the full model's BGL settings.
_base_ = ['../centerpoint_pillar/centerpoint_pillar_vod.py']
model = dict(pts_bbox_head=dict(loss_gaussian=dict(_delete_=True, type='BoxGaussianLoss', a=[3.0, 1.0, 1.0],
                                                   loss_weight=1.0),
                                bgl_xy_in_cells=True))
