"""Sizes and layout of the CenterPoint box code and of the decoded boxes."""

# Head outputs concatenated, in this order, into the regression code; `vel` follows when present.
REGRESSION_HEADS = ("reg", "height", "dim", "rot")
VELOCITY_HEAD = "vel"

# Code: centre offset in cells (2), z of the gravity centre, log dx, log dy, log dz, sin yaw, cos yaw.
BOX_CODE_SIZE = 8
# ... followed by vx, vy.
BOX_CODE_SIZE_WITH_VELOCITY = 10

# Decoded box: x, y, z, dx, dy, dz, yaw (then vx, vy with velocity); the coder's `code_size`.
BOX_SIZE = 7
BOX_SIZE_WITH_VELOCITY = 9


def box_code_size(with_velocity: bool) -> int:
    """Length of the regression code (and of `train_cfg.code_weights`)."""
    return BOX_CODE_SIZE_WITH_VELOCITY if with_velocity else BOX_CODE_SIZE


def box_size(with_velocity: bool) -> int:
    """Length of a decoded box (the coder's `code_size`)."""
    return BOX_SIZE_WITH_VELOCITY if with_velocity else BOX_SIZE
