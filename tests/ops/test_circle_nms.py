"""circle_nms: the compiled CPU op against a plain-Python greedy scan written from the definition, against the
vectorised torch reference bit for bit, its errors, and its export as a single graph node."""
import numpy as np
import pytest
import torch

from rgd3d_plugin.ops import dispatch
from rgd3d_plugin.ops.circle_nms import circle_nms
from rgd3d_plugin.ops.circle_nms_ref import circle_nms_ref

needs_op = pytest.mark.skipif(not dispatch.has_backend("cpu", "circle_nms", "circle_nms"),
                              reason="rgd3d_plugin._C with circle_nms is not built")


def greedy_scan(centers: np.ndarray, valid: np.ndarray, thresh: float, post_max_size: int) -> np.ndarray:
    """One row by the definition: visit candidates in order; keep each one not yet suppressed and suppress every
    later one whose squared distance, rounded in the centres' dtype after each operation, is <= thresh."""
    dtype = centers.dtype.type
    thresh = dtype(thresh)
    keep = np.zeros(len(valid), bool)
    suppressed = ~valid.copy()
    for i in range(len(valid)):
        if keep.sum() == post_max_size:
            break
        if suppressed[i]:
            continue
        keep[i] = True
        for j in range(i + 1, len(valid)):
            dx, dy = dtype(centers[j, 0] - centers[i, 0]), dtype(centers[j, 1] - centers[i, 1])
            if dtype(dtype(dx * dx) + dtype(dy * dy)) <= thresh:
                suppressed[j] = True
    return keep


def _case(seed: int, b: int, k: int, dtype: torch.dtype):
    gen = torch.Generator().manual_seed(seed)
    centers = (torch.rand(b, k, 2, generator=gen, dtype=torch.float64) * 12).to(dtype)
    if k >= 8:
        centers[:, 3] = centers[:, 1]  # duplicates: distance 0
        centers[:, 5] = centers[:, 4] + torch.tensor([0.5, 0.0], dtype=dtype)  # exactly 0.25 apart (squared)
        centers[:, 7, 0] = float("nan")  # suppresses nothing, is suppressed by nothing, but can be kept
    valid = torch.rand(b, k, generator=gen) > 0.15
    return centers, valid


@needs_op
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("b, k", [(1, 1), (1, 8), (3, 120), (2, 350), (4, 1000)])
def test_compiled_equals_the_definition_and_the_reference(dtype, b, k):
    centers, valid = _case(b * 1000 + k, b, k, dtype)
    for thresh, post in ((0.25, 83), (0.85, 500), (4.0, 5), (0.3, 1), (12.0, 0)):
        got = circle_nms(centers, valid, thresh, post)
        assert got.dtype == torch.bool and got.shape == (b, k)
        for row in range(b):
            want = greedy_scan(centers[row].numpy(), valid[row].numpy(), thresh, post)
            np.testing.assert_array_equal(got[row].numpy(), want, err_msg=f"thresh {thresh}, post {post}")
        assert torch.equal(got, circle_nms_ref(centers, valid, thresh, post))
        assert torch.equal(got, circle_nms(centers, valid, thresh, post, backend="torch"))


@needs_op
def test_the_threshold_is_inclusive_and_rounded_to_the_centres_dtype():
    # 0.25 apart squared: kept apart below 0.25, suppressed at it; 0.1 is not a float32, the comparison is
    # in float32 as in the reference.
    centers = torch.tensor([[[0.0, 0.0], [0.5, 0.0], [0.0, 0.1]]])
    valid = torch.ones(1, 3, dtype=torch.bool)
    assert circle_nms(centers, valid, 0.25, 10).tolist() == [[True, False, False]]
    assert circle_nms(centers, valid, 0.2499, 10).tolist() == [[True, True, False]]
    assert circle_nms(centers, valid, 0.01, 10).tolist() == circle_nms_ref(centers, valid, 0.01, 10).tolist()


@needs_op
def test_empty_inputs_and_non_contiguous_centres():
    for b, k in ((0, 5), (2, 0)):
        out = circle_nms(torch.zeros(b, k, 2), torch.ones(b, k, dtype=torch.bool), 1.0, 10)
        assert out.shape == (b, k) and not out.any()
    boxes = torch.rand(2, 50, 7) * 5  # the head passes the first two columns of its decoded boxes
    valid = torch.ones(2, 50, dtype=torch.bool)
    assert torch.equal(circle_nms(boxes[..., :2], valid, 0.5, 83), circle_nms_ref(boxes[..., :2], valid, 0.5, 83))


@pytest.mark.parametrize("args, error, message", [
    ((torch.zeros(2, 3), torch.ones(2, 3, dtype=torch.bool), 1.0, 5), ValueError,
     r"centers must have shape \[B, K, 2\]"),
    ((torch.zeros(1, 3, 2, dtype=torch.int32), torch.ones(1, 3, dtype=torch.bool), 1.0, 5), TypeError,
     "centers must be float32 or float64, got torch.int32"),
    ((torch.zeros(1, 3, 2), torch.ones(1, 4, dtype=torch.bool), 1.0, 5), ValueError,
     r"valid must have shape \[B, K\] = \[1, 3\], got \[1, 4\]"),
    ((torch.zeros(1, 3, 2), torch.ones(1, 3), 1.0, 5), TypeError, "valid must be bool, got torch.float32"),
    ((torch.zeros(1, 3, 2), torch.ones(1, 3, dtype=torch.bool), 1.0, -1), ValueError,
     "post_max_size must be an int >= 0, got -1"),
    ((torch.zeros(1, 3, 2), torch.ones(1, 3, dtype=torch.bool), "1", 5), TypeError, "dist_thresh must be a number"),
    (([[0.0, 0.0]], torch.ones(1, 1, dtype=torch.bool), 1.0, 5), TypeError, "centers must be a Tensor, got list"),
    ((torch.zeros(1, 1, 2), [True], 1.0, 5), TypeError, "valid must be a Tensor, got list"),
])
def test_bad_input_is_named(args, error, message):
    with pytest.raises(error, match=message):
        circle_nms(*args)


@needs_op
def test_opcheck():
    centers, valid = _case(5, 2, 40, torch.float32)
    torch.library.opcheck(torch.ops.rgd3d_plugin.circle_nms.default, (centers, valid, 0.85, 83))


@needs_op
def test_the_compiled_kernel_checks_its_inputs_too():
    with pytest.raises(ValueError, match=r"circle_nms: valid must have shape \[B, K\]"):
        torch.ops.rgd3d_plugin.circle_nms(torch.zeros(1, 3, 2), torch.ones(1, 4, dtype=torch.bool), 1.0, 5)
    with pytest.raises(ValueError, match="post_max_size must be >= 0"):
        torch.ops.rgd3d_plugin.circle_nms(torch.zeros(1, 3, 2), torch.ones(1, 3, dtype=torch.bool), 1.0, -2)


def test_auto_falls_back_to_the_reference_without_a_compiled_backend(monkeypatch):
    centers, valid = _case(3, 2, 60, torch.float32)
    monkeypatch.setattr(dispatch, "has_backend", lambda device_type, op_name, library_op: False)
    assert torch.equal(circle_nms(centers, valid, 0.85, 83), circle_nms_ref(centers, valid, 0.85, 83))


class _TopKThenNMS(torch.nn.Module):
    """Scores [K] -> the kept mask of the top 40, as the head's decoding feeds circle_nms."""

    def forward(self, centers, scores):
        order = scores.argsort(descending=True)[:40]
        top = centers[order].unsqueeze(0)
        return circle_nms(top, (scores[order] > 0.2).unsqueeze(0), 0.85, 83)


@needs_op
def test_export_keeps_one_op_node_instead_of_unrolled_rounds():
    module = _TopKThenNMS()
    gen = torch.Generator().manual_seed(1)
    centers, scores = torch.rand(60, 2, generator=gen) * 6, torch.rand(60, generator=gen)
    program = torch.export.export(module, (centers, scores), strict=False)
    targets = [str(node.target) for node in program.graph.nodes if node.op == "call_function"]
    assert targets.count("rgd3d_plugin.circle_nms.default") == 1
    assert len(targets) < 15, targets  # the reference would add 83 rounds of a dozen ops each
    other = (torch.rand(60, 2, generator=gen) * 6, torch.rand(60, generator=gen))
    assert torch.equal(program.module()(*other), module(*other))


@needs_op
def test_a_build_older_than_an_op_is_named():
    with pytest.raises(RuntimeError, match=r"some_op: rgd3d_plugin._C has no such op .*rebuild it"):
        dispatch.require_backend("cpu", "some_op", "no_such_library_op")
