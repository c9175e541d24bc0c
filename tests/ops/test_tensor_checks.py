"""ops.tensor_checks: each check's message against hand-written cases, eagerly and as a fake kernel runs it."""
import re

import pytest
import torch
from torch._subclasses.fake_tensor import FakeTensorMode
from torch.fx.experimental.symbolic_shapes import GuardOnDataDependentSymNode, ShapeEnv

from rgd3d_plugin.ops.tensor_checks import FLOATS, check_tensor

X = torch.zeros(4, 3)
MEANS = torch.zeros(4, 3, dtype=torch.float64)

# (value, check_tensor arguments after the value, error, the whole message)
BAD = [
    ([[0.0]], dict(shape=("N", 3)), TypeError, "op: x must be a Tensor, got list"),
    (X, dict(shape=("N",)), ValueError, "op: x must have shape [N], got [4, 3]"),
    (X, dict(shape=("N", 2)), ValueError, "op: x must have shape [N, 2], got [4, 3]"),
    (X, dict(shape=(("N", 5), 3)), ValueError, "op: x must have shape [N, 3] = [5, 3], got [4, 3]"),
    (X, dict(shape=(("B", 4), ("K", 2))), ValueError, "op: x must have shape [B, K] = [4, 2], got [4, 3]"),
    (X, dict(shape=(("N", 4), "C", 1)), ValueError, "op: x must have shape [N, C, 1] = [4, C, 1], got [4, 3]"),
    (X, dict(shape=(5, 3)), ValueError, "op: x must have shape [5, 3], got [4, 3]"),
    (X, dict(shape=("M", 4), note="(batch, z, y, x)"), ValueError,
     "op: x must have shape [M, 4] (batch, z, y, x), got [4, 3]"),
    (X, dict(shape=("N", 3), dtypes=torch.int64), TypeError, "op: x must be int64, got torch.float32"),
    (X, dict(shape=("N", 3), dtypes=(torch.float64, torch.float16)), TypeError,
     "op: x must be float64 or float16, got torch.float32"),
    (X.int(), dict(shape=("N", 3), dtypes=(torch.float32, torch.float64, torch.bfloat16)), TypeError,
     "op: x must be float32, float64 or bfloat16, got torch.int32"),
    (X, dict(shape=("N", 3), like=("means", MEANS)), TypeError,
     "op: x must be float64, the dtype of means, got torch.float32"),
    (X.to("meta"), dict(shape=("N", 3), dtypes=FLOATS, like=("means", MEANS)), ValueError,
     "op: x is on meta but means is on cpu"),
    (X.to("meta"), dict(shape=("N", 3), like=("means", MEANS.float())), ValueError,
     "op: x is on meta but means is on cpu"),
    # The first problem is the one named: shape before dtype, dtype before device.
    (X.int().to("meta"), dict(shape=("N", 2), dtypes=FLOATS, like=("means", MEANS)), ValueError,
     "op: x must have shape [N, 2], got [4, 3]"),
    (X.int().to("meta"), dict(shape=("N", 3), dtypes=FLOATS, like=("means", MEANS)), TypeError,
     "op: x must be float32 or float64, got torch.int32"),
]


@pytest.mark.parametrize("fake", [False, True])
@pytest.mark.parametrize("value, kwargs, error, message", BAD)
def test_each_check_names_the_op_the_argument_the_expected_and_what_came(value, kwargs, error, message, fake):
    with pytest.raises(error, match=f"^{re.escape(message)}$"):
        check_tensor("op", "x", value, **kwargs, fake=fake)


@pytest.mark.parametrize("fake", [False, True])
@pytest.mark.parametrize("value, kwargs", [
    (X, dict(shape=("N", 3))),
    (X, dict(shape=(("N", 4), "C"), dtypes=FLOATS)),
    (torch.zeros(0, 3), dict(shape=(("N", 0), 3), dtypes=torch.float32)),
    (torch.zeros(2, 0, 2), dict(shape=("B", "K", 2))),
    (torch.zeros(()), dict(shape=())),
    (X.double(), dict(shape=(4, 3), like=("means", MEANS))),
    (torch.zeros(4, dtype=torch.bool), dict(shape=(("N", 4),), dtypes=torch.bool, like=("means", MEANS))),
])
def test_a_matching_tensor_passes(value, kwargs, fake):
    check_tensor("op", "x", value, **kwargs, fake=fake)


def test_fake_checks_defer_data_dependent_sizes_that_eager_checks_cannot_decide():
    # Two unbacked sizes (what torch.export makes of a data-dependent row count): an eager comparison would need
    # their values; the fake kernel's check records a run-time assertion instead and returns.
    shape_env = ShapeEnv()
    with FakeTensorMode(shape_env=shape_env):
        rows, other = shape_env.create_unbacked_symint(), shape_env.create_unbacked_symint()
        torch._check(rows >= 0)
        torch._check(other >= 0)
        x = torch.empty(rows, 3)
        check_tensor("op", "x", x, (("N", rows), 3), FLOATS, fake=False)  # the same size: no question to decide
        with pytest.raises(GuardOnDataDependentSymNode):
            check_tensor("op", "x", x, (("N", other), 3), FLOATS)
        check_tensor("op", "x", x, (("N", other), 3), FLOATS, fake=True)
        with pytest.raises(ValueError, match=r"^op: x must have shape \[N, 2\] = \[u\d+, 2\], got \[u\d+, 3\]$"):
            check_tensor("op", "x", x, (("N", other), 2), FLOATS, fake=True)  # decidable: still raises at once
