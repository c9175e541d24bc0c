"""The box-code sizes against mmdet3d's CenterPoint layout: the regression code is the branches' channels
concatenated in REGRESSION_HEADS order, and a decoded box is x, y, z, dx, dy, dz, yaw (then vx, vy)."""
from rgd3d_plugin.models.layers import (
    BOX_CODE_SIZE,
    BOX_CODE_SIZE_WITH_VELOCITY,
    BOX_SIZE,
    BOX_SIZE_WITH_VELOCITY,
    REGRESSION_HEADS,
    VELOCITY_HEAD,
    box_code_size,
    box_size,
)

# mmdet3d's CenterPoint configs: (output channels, convolutions) of each regression branch.
MMDET3D_COMMON_HEADS = dict(reg=(2, 2), height=(1, 2), dim=(3, 2), rot=(2, 2), vel=(2, 2))


def test_the_code_is_the_branches_concatenated():
    code = sum(MMDET3D_COMMON_HEADS[name][0] for name in REGRESSION_HEADS)
    assert code == BOX_CODE_SIZE == box_code_size(with_velocity=False) == 8
    with_velocity = code + MMDET3D_COMMON_HEADS[VELOCITY_HEAD][0]
    assert with_velocity == BOX_CODE_SIZE_WITH_VELOCITY == box_code_size(with_velocity=True) == 10


def test_a_decoded_box_has_one_yaw_where_the_code_has_sin_and_cos():
    assert box_size(with_velocity=False) == BOX_SIZE == 7 == BOX_CODE_SIZE - 1
    assert box_size(with_velocity=True) == BOX_SIZE_WITH_VELOCITY == 9 == BOX_CODE_SIZE_WITH_VELOCITY - 1
