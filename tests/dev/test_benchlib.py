"""dev/benchlib.py, the module the dev benchmarks share: the Gaussians they time and how they time."""
import importlib.util

import pytest
import torch

from tests import REPO_ROOT

_SPEC = importlib.util.spec_from_file_location("benchlib", REPO_ROOT / "dev" /
                                               "benchlib.py")
benchlib = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(benchlib)


@pytest.mark.parametrize("frame", benchlib.SPLAT_FRAMES, ids=lambda f: f"{f[0]}-{f[3]}")
def test_gaussians_lie_on_the_frame_with_the_stated_ranges(frame):
    _, bev_range, _, per_frame = frame
    means, scales, rotations, opacities, features, batch_idx = benchlib.make_gaussians(bev_range, per_frame, 3)
    n = 3 * per_frame
    assert [tuple(t.shape) for t in (means, scales, rotations, opacities, features, batch_idx)] == [
        (n, 3), (n, 3), (n, 4), (n,), (n, benchlib.CHANNELS), (n,)]
    assert (means[:, 0] >= bev_range[0]).all() and (means[:, 0] <= bev_range[2]).all()
    assert (means[:, 1] >= bev_range[1]).all() and (means[:, 1] <= bev_range[3]).all()
    assert (means[:, 2] >= -3).all() and (means[:, 2] <= 2).all()
    assert (scales >= 0.1).all() and (scales <= 0.6).all() and (opacities >= 0.2).all() and (opacities <= 1).all()
    assert batch_idx.tolist() == [b for b in range(3) for _ in range(per_frame)]
    again = benchlib.make_gaussians(bev_range, per_frame, 3)
    assert all(torch.equal(a, b) for a, b in zip(again, (means, scales, rotations, opacities, features, batch_idx)))


def test_machine_names_the_core_count():
    assert "cores" in benchlib.machine()
