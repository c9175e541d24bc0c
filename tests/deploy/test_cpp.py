"""examples/cpp_inference built with CMake against the torch wheel's libtorch: its boxes equal the Python
runner's and eager's within the parity tolerances (1e-4 m, 1e-4 rad, 1e-5), for the RGD3D and the
CenterPoint-Pillar packages."""
import importlib.util
import shutil
import subprocess

import pytest
import torch

from rgd3d_plugin.deploy import load
from tests import REPO_ROOT
from tests.deploy.helpers import (
    DEMO_CONFIG,
    assert_parity,
    eager,
    parse_detect_output,
    raw_frame,
    real_frames,
    synthetic_frames,
)
from tests.no_skip import machine_has

pytestmark = [pytest.mark.slow,
              machine_has(shutil.which("cmake") is not None and shutil.which("c++") is not None,
                          "CMake and a C++ compiler")]
EXAMPLE = REPO_ROOT / "examples" / "cpp_inference"


@pytest.fixture(scope="module")
def detect(tmp_path_factory):
    """The built rgd3d_detect, and the op library it loads."""
    build = tmp_path_factory.mktemp("cpp_inference")
    for cmd in (["cmake", "-S", str(EXAMPLE), "-B", str(build), f"-DCMAKE_PREFIX_PATH={torch.utils.cmake_prefix_path}"],
                ["cmake", "--build", str(build)]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return build / "rgd3d_detect", importlib.util.find_spec("rgd3d_plugin._C").origin


def run_detect(detect, package, frame):
    """(boxes [K, 7], scores [K], labels [K]) parsed from the example's output."""
    binary, op_library = detect
    proc = subprocess.run([str(binary), op_library, str(package), str(frame)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return parse_detect_output(proc.stdout)


def _check(detect, package, model, frames):
    runner = load(str(package))
    for frame in frames:
        got = run_detect(detect, package, frame)
        # Within the parity tolerances, not bit for bit: a C++ process with two threads can split the
        # inductor kernels' reductions differently from this one.
        assert_parity(got, runner(raw_frame(frame)), f"{frame.name} (C++ vs the Python runner)")
        assert_parity(got, eager(model, raw_frame(frame)), f"{frame.name} (C++ vs eager)")


@pytest.fixture(scope="module")
def demo_model(demo_checkpoint):
    from rgd3d_plugin.apis import init_detector

    return init_detector(str(DEMO_CONFIG), str(demo_checkpoint))


def test_cpp_example_on_the_demo_package_and_synthetic_frames(detect, demo_package, demo_model, demo_dir):
    _check(detect, demo_package[0], demo_model, synthetic_frames(demo_dir, 3))


def test_cpp_example_on_the_demo_package_and_the_real_frames(vod_example, detect, demo_package, demo_model):
    _check(detect, demo_package[0], demo_model, real_frames(vod_example))


def test_cpp_example_on_the_pillar_package(vod_example, detect, pillar_model_and_package):
    model, package = pillar_model_and_package
    _check(detect, package, model, real_frames(vod_example))


def test_cpp_example_errors(detect, demo_package, tmp_path):
    binary, op_library = detect
    (tmp_path / "bad.bin").write_bytes(b"\0" * 30)
    (tmp_path / "empty.bin").write_bytes(b"")
    cases = [([op_library, demo_package[0], tmp_path / "bad.bin"],
              "bad.bin: 30 bytes is not a multiple of 28 bytes (7 float32 columns per point)"),
             ([tmp_path / "no_C.so", demo_package[0], tmp_path / "bad.bin"], "cannot load the op library"),
             ([op_library, demo_package[0]], "usage:")]
    for args, message in cases:
        proc = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True, timeout=300)
        assert proc.returncode != 0 and message in proc.stderr, proc.stderr
    proc = subprocess.run([str(binary), op_library, str(demo_package[0]), str(tmp_path / "empty.bin")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "points 0 boxes 0"
