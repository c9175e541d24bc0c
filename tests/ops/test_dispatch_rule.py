"""The one backend rule of every op (`dispatch.select_backend`), in a process where `rgd3d_plugin._C` is missing:
`backend='auto'` runs the pure-PyTorch reference after one warning per op, a compiled backend by name raises."""
import json
import subprocess
import sys

import torch

from rgd3d_plugin.ops import bev_gaussian_splat, build_info, circle_nms, radius_neighbors
from tests import REPO_ROOT

# Runs the three ops twice each with backend='auto' and once with backend='cpu' with the library blocked, and
# saves the outputs and what was warned and raised.
_WITHOUT_LIBRARY = r"""
import importlib.abc, json, sys, warnings
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == "rgd3d_plugin._C": raise ImportError("blocked for the test")
sys.meta_path.insert(0, Block())
import torch
sys.path.insert(0, sys.argv[2])
from tests.ops.test_dispatch_rule import CALLS
outputs, raised = {}, {}
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    for name, call in CALLS.items():
        outputs[name] = [call("auto"), call("auto")]
        try:
            call("cpu")
        except RuntimeError as err:
            raised[name] = str(err)
torch.save(outputs, sys.argv[1] + ".pt")
json.dump(dict(warned=[str(w.message) for w in caught if w.category is RuntimeWarning], raised=raised),
          open(sys.argv[1] + ".json", "w"))
"""


def _splat(backend):
    gen = torch.Generator().manual_seed(0)
    n = 7
    return bev_gaussian_splat(torch.rand(n, 3, generator=gen) * 4, torch.full((n, 3), 0.4),
                              torch.randn(n, 4, generator=gen), torch.full((n,), 0.7),
                              torch.randn(n, 2, generator=gen), torch.tensor([0, 1, 1, 0, 1, 0, 0]), 2,
                              (0.0, -4.0, 8.0, 4.0), (12, 16), backend=backend)


def _radius(backend):
    gen = torch.Generator().manual_seed(1)
    return radius_neighbors(torch.rand(40, 3, generator=gen) * 3, None, 0.8, backend=backend)


def _circle(backend):
    gen = torch.Generator().manual_seed(2)
    centers = torch.rand(2, 30, 2, generator=gen) * 5
    return circle_nms(centers, torch.rand(2, 30, generator=gen) > 0.2, 0.85, 10, backend=backend)


CALLS = {"bev_gaussian_splat": _splat, "radius_neighbors": _radius, "circle_nms": _circle}


def test_auto_runs_the_reference_with_one_warning_and_a_named_backend_raises(tmp_path):
    out = tmp_path / "run"
    subprocess.run([sys.executable, "-c", _WITHOUT_LIBRARY, str(out), str(REPO_ROOT)], check=True)
    report = json.loads(out.with_suffix(".json").read_text())
    outputs = torch.load(out.with_suffix(".pt"))
    for name, call in CALLS.items():
        warned = [m for m in report["warned"] if m.startswith(f"{name}:")]
        assert len(warned) == 1, (name, report["warned"])  # once per op and device, not per call
        assert "rgd3d_plugin._C is not available" in warned[0] and "pip install -e ." in warned[0]
        assert "backend='auto' runs the pure-PyTorch reference" in warned[0]
        assert "pip install -e ." in report["raised"][name] and report["raised"][name].startswith(f"{name}:")
        reference = call("torch")
        for auto in outputs[name]:  # the reference's answer, exactly
            for got, want in zip(auto if isinstance(auto, tuple) else (auto,),
                                 reference if isinstance(reference, tuple) else (reference,)):
                assert torch.equal(got, want), name
    if build_info()["cpu"]:  # the compiled backend gives what the fallback gave (the splat to within rounding)
        torch.testing.assert_close(_splat("cpu"), outputs["bev_gaussian_splat"][0], rtol=1e-5, atol=1e-6)
        assert all(torch.equal(a, b) for a, b in zip(_radius("cpu"), outputs["radius_neighbors"][0]))
        assert torch.equal(_circle("cpu"), outputs["circle_nms"][0])
