"""examples/openvino_cpp built with CMake against the `openvino` wheel's OpenVINOConfig.cmake (no torch): its
boxes equal the Python loader's within the parity tolerances (1e-4 m, 1e-4 rad, 1e-5) on the three real VoD
frames and two synthetic ones, and its errors are one line."""
import os
import shutil
import subprocess

import pytest

from rgd3d_plugin.deploy import load
from tests import REPO_ROOT
from tests.deploy.helpers import assert_parity, parse_detect_output, raw_frame, real_frames, synthetic_frames
from tests.no_skip import machine_has

pytestmark = [pytest.mark.slow,
              machine_has(shutil.which("cmake") is not None and shutil.which("c++") is not None,
                          "CMake and a C++ compiler")]
EXAMPLE = REPO_ROOT / "examples" / "openvino_cpp"


@pytest.fixture(scope="module")
def detect(tmp_path_factory, openvino_fp32):
    """The built rgd3d_ov_detect."""
    import openvino

    build = tmp_path_factory.mktemp("openvino_cpp")
    cmake_dir = os.path.join(os.path.dirname(openvino.__file__), "cmake")
    for cmd in (["cmake", "-S", str(EXAMPLE), "-B", str(build), f"-DOpenVINO_DIR={cmake_dir}",
                 "-DCMAKE_BUILD_TYPE=Release"],
                ["cmake", "--build", str(build), "-j", "2"]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return build / "rgd3d_ov_detect"


def run_detect(detect, folder, frame):
    """(boxes [K, 7], scores [K], labels [K]) parsed from the example's output."""
    proc = subprocess.run([str(detect), str(folder), str(frame)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return parse_detect_output(proc.stdout)


def test_the_cpp_example_equals_the_python_loader(detect, openvino_fp32, vod_example, demo_dir):
    folder = openvino_fp32[0]
    runner = load(str(folder))
    boxes = 0
    for frame in real_frames(vod_example) + synthetic_frames(demo_dir, 2):
        got = run_detect(detect, folder, frame)
        assert_parity(got, runner(raw_frame(frame).numpy()), f"{frame.name} (C++ vs Python)")
        boxes += len(got[0])
    assert boxes > 0


def test_the_cpp_examples_errors(detect, openvino_fp32, tmp_path):
    bad = tmp_path / "bad.bin"
    bad.write_bytes(b"\0" * 12)  # 3 floats: not a multiple of 7 columns
    proc = subprocess.run([str(detect), str(openvino_fp32[0]), str(bad)], capture_output=True, text=True)
    assert proc.returncode == 1 and proc.stderr.strip() == (
        f"error: {bad}: 12 bytes is not a multiple of 28 bytes (7 float32 columns per point)")
    proc = subprocess.run([str(detect), str(tmp_path), str(bad)], capture_output=True, text=True)
    assert proc.returncode == 1 and "rgd3d_model.json not found (not an exported OpenVINO folder" in proc.stderr
