"""How the tools end on a bad input (`rgd3d_plugin.cli.errors.run_tool`): one line naming the file, exit code 2;
and how they end on a bug: the traceback, as Python prints it."""
import os
import subprocess
import sys

import numpy as np
import pytest

from rgd3d_plugin.apis.pcd import read_pcd
from rgd3d_plugin.cli.errors import BAD_INPUT_EXIT_CODE, diagnosed_message
from tests import REPO_ROOT
from tests.no_skip import skip_machine_lacks


def _tool(name, *args, cwd):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["OMP_NUM_THREADS"] = "1"
    return subprocess.run([sys.executable, str(REPO_ROOT / "tools" / name), *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300, env=env)


def _one_error_line(proc) -> str:
    assert proc.returncode == BAD_INPUT_EXIT_CODE == 2, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    return lines[0]


def test_a_missing_folder_is_one_line_naming_it(tmp_path):
    proc = _tool("eval_kitti.py", tmp_path / "no_gt", tmp_path, cwd=tmp_path)
    assert _one_error_line(proc) == f"error: ground-truth label folder not found: {tmp_path / 'no_gt'}"


def test_a_malformed_label_file_is_one_line_naming_the_file_and_line(tmp_path):
    (tmp_path / "gt").mkdir()
    (tmp_path / "pred").mkdir()
    (tmp_path / "gt" / "000001.txt").write_text("Car 0 0\n")
    (tmp_path / "pred" / "000001.txt").write_text("")
    (tmp_path / "ids.txt").write_text("000001\n")
    line = _one_error_line(_tool("eval_kitti.py", "gt", "pred", "--frame-ids", "ids.txt", cwd=tmp_path))
    assert line.startswith("error: gt/000001.txt:1: a KITTI label line has 15 or 16 fields") and line.endswith("got 3")


def test_a_missing_config_is_one_line_naming_it(tmp_path):
    proc = _tool("train.py", tmp_path / "none.py", cwd=tmp_path)
    assert _one_error_line(proc) == f"error: config {tmp_path / 'none.py'} does not exist"


_TOOL_WITH = """
import sys
from rgd3d_plugin.cli.errors import run_tool

def main():
    {body}

run_tool(main)
"""


@pytest.mark.parametrize("body, code, diagnosed", [
    ("raise ValueError(sys.argv[1] + ': the header is broken')", 2, True),  # the tool's own diagnosis
    ("return 3", 3, False),  # main's exit code goes through
    ("return {'a': 1}", 0, False),  # a result dict (what main() gives a test) means success
    ("{}['missing']", 1, False),  # a bug: Python's traceback and exit code
    ("import json; json.loads('{')", 1, False),  # ValueError raised inside the standard library: not ours
])
def test_run_tool_tells_a_diagnosis_from_a_bug(tmp_path, body, code, diagnosed):
    script = tmp_path / "some_tool.py"
    script.write_text(_TOOL_WITH.format(body=body))
    proc = subprocess.run([sys.executable, str(script), "frame.pcd"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == code, proc.stderr
    if diagnosed:
        assert proc.stderr == "error: frame.pcd: the header is broken\n"
    elif code == 1:
        assert proc.stderr.startswith("Traceback (most recent call last):") and "error: " not in proc.stderr


def test_only_errors_raised_by_the_package_or_the_tool_are_diagnoses(tmp_path):
    path = tmp_path / "bad.pcd"
    path.write_text("VERSION 0.7\nFIELDS x\nSIZE 4\nTYPE F\nCOUNT 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary\nabc")
    with pytest.raises(ValueError) as ours:
        read_pcd(str(path))
    assert diagnosed_message(ours.value, __file__) == f"{path}: binary PCD data holds 3 bytes, but 2 points of " \
                                                      "4 bytes need 8: the file is truncated"
    assert diagnosed_message(ours.value, str(tmp_path / "other_tool.py")) is not None  # raised in the package
    with pytest.raises(ValueError) as numpys:
        np.zeros(3).reshape(2, 2)
    assert diagnosed_message(numpys.value, str(tmp_path / "other_tool.py")) is None
    with pytest.raises(KeyError) as bug:
        {}["x"]
    assert diagnosed_message(bug.value, __file__) is None  # not an input error, wherever it was raised


def test_a_multi_line_message_becomes_one_line():
    def raise_it():
        raise FileNotFoundError("first\n  second")

    with pytest.raises(FileNotFoundError) as err:
        raise_it()
    assert diagnosed_message(err.value, __file__) == "first second"


_LABEL_LINE = "Car 0 0 0 100 100 200 200 1.5 1.6 3.9 2.0 1.0 10.0 0.1"


def test_a_binary_result_file_is_one_line_naming_the_file_and_line(tmp_path):
    (tmp_path / "gt").mkdir()
    (tmp_path / "pred").mkdir()
    (tmp_path / "gt" / "000001.txt").write_text(_LABEL_LINE + "\n")
    (tmp_path / "pred" / "000001.txt").write_bytes(f"{_LABEL_LINE} 0.9\n".encode() + b"\x89PNG\r\n\x1a\x00\xff")
    line = _one_error_line(_tool("eval_kitti.py", "gt", "pred", cwd=tmp_path))
    assert line == "error: pred/000001.txt:2: not a line of text (byte 0x89 at column 1): a KITTI label file is text"


def test_a_negative_detection_size_is_named_by_file_and_line(tmp_path):
    (tmp_path / "gt").mkdir()
    (tmp_path / "pred").mkdir()
    (tmp_path / "gt" / "000001.txt").write_text(_LABEL_LINE + "\nDontCare -1 -1 -10 0 0 1 1 -1 -1 -1 -1000 -1000 "
                                                              "-1000 -10\n")  # KITTI's placeholder sizes: fine
    fields = _LABEL_LINE.split()
    fields[9] = "-0.5"  # the width
    (tmp_path / "pred" / "000001.txt").write_text(f"{_LABEL_LINE} 0.9\n{' '.join(fields)} 0.8\n")
    line = _one_error_line(_tool("eval_kitti.py", "gt", "pred", cwd=tmp_path))
    assert line == "error: pred/000001.txt:2: a detection's width is negative: '-0.5'"

_STORAGE_TOOL = """
import errno, json, sys
from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.runtime.atomic_write import atomic_write
from rgd3d_plugin.runtime.output_record import declare_outputs

def main():
    if sys.argv[1] == "declared":
        declare_outputs("work", "rerun the same command with --resume auto",
                        saved_last=lambda: "the last complete checkpoint is work/epoch_1.pth")
    atomic_write("done.json", "{}")
    if sys.argv[2] == "write":
        with open("/dev/full", "w") as f:  # a real ENOSPC, raised inside the standard library's io
            json.dump({"a": 1}, f)
    elif sys.argv[2] == "EROFS":
        raise OSError(errno.EROFS, "Read-only file system", "work/log.json")
    else:
        raise OSError(errno.EIO, "Input/output error", "work/log.json")

run_tool(main)
"""


@pytest.mark.parametrize("declared, failure, expected", [
    ("declared", "write", "error: the outputs in work: No space left on device (ENOSPC). Saved: the last complete "
                          "checkpoint is work/epoch_1.pth. To go on, free some space, then rerun the same command "
                          "with --resume auto."),
    ("undeclared", "write", "error: an output: No space left on device (ENOSPC). Saved: the last file saved "
                            "completely is done.json. To go on, free some space, then rerun the same command."),
    ("undeclared", "EROFS", "error: work/log.json: Read-only file system (EROFS). Saved: the last file saved "
                            "completely is done.json. To go on, make it writable (or choose another folder), then "
                            "rerun the same command."),
    ("undeclared", "EIO", None),  # any other OSError is no diagnosis: its traceback stays
])
def test_storage_errors_are_one_line_wherever_raised(tmp_path, declared, failure, expected):
    if failure == "write" and not os.path.exists("/dev/full"):
        skip_machine_lacks("/dev/full (the device whose writes fail with ENOSPC)")
    script = tmp_path / "writer_tool.py"
    script.write_text(_STORAGE_TOOL)
    proc = subprocess.run([sys.executable, str(script), declared, failure], capture_output=True, text=True,
                          timeout=60, cwd=tmp_path)
    if expected is None:
        assert proc.returncode == 1 and proc.stderr.startswith("Traceback")
        assert not any(line.startswith("error: ") for line in proc.stderr.splitlines())
    else:
        assert _one_error_line(proc) == expected


def test_the_error_reporting_loads_neither_torch_nor_mmengine():
    code = ("import sys, rgd3d_plugin.cli.errors; "
            "print(sorted(m for m in ('torch', 'mmengine', 'numpy') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stderr
