"""An editable install gets the start-up hook's `.pth` from the project's build backend (build_backend/).

Builds the editable wheel through the backend's PEP 660 hook, as pip does (without the op library: the wheel of an
editable install holds no code of ours), checks that it carries the `.pth` and a RECORD that lists every file
with its true hash, installs it into a throw-away venv that borrows this interpreter's site-packages, and reads a
`rgd3d_plugin::` base there in a process that imported only mmengine (tests/packaging/startup_probe.py).
"""
import base64
import hashlib
import os
import pathlib
import subprocess
import sys
import sysconfig
import zipfile

import pytest

from tests import REPO_ROOT
from tests.packaging.config_results import result_line

pytestmark = pytest.mark.slow

BUILD = ("import sys; sys.path.insert(0, 'build_backend'); import rgd3d_build_backend as backend; "
         "print(backend.build_editable(sys.argv[1]))")


def _run(cmd, cwd, **env):
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")
             and not k.startswith("RGD3D_NO_")}
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env={**clean, **env}, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, f"{cmd} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _sha256(data: bytes) -> str:
    return "sha256=" + base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()


@pytest.fixture(scope="module")
def editable_wheel(tmp_path_factory) -> pathlib.Path:
    out = tmp_path_factory.mktemp("editable")
    name = _run([sys.executable, "-c", BUILD, out], cwd=REPO_ROOT, RGD3D_WITH_OPS="0").stdout.split()[-1]
    return out / name


def test_the_editable_wheel_carries_the_pth_and_a_true_record(editable_wheel):
    with zipfile.ZipFile(editable_wheel) as wheel:
        names = wheel.namelist()
        assert wheel.read("rgd3d_plugin_startup.pth") == b"import rgd3d_plugin_startup\n"
        assert any(n.startswith("__editable__") and n.endswith(".pth") for n in names)  # setuptools' own finder
        record_name = [n for n in names if n.endswith(".dist-info/RECORD")]
        assert len(record_name) == 1
        record = [line.split(",") for line in wheel.read(record_name[0]).decode().splitlines()]
        assert sorted(path for path, _, _ in record) == sorted(names)
        for path, digest, size in record:
            if path != record_name[0]:  # the RECORD lists itself without a hash
                data = wheel.read(path)
                assert (digest, int(size)) == (_sha256(data), len(data)), path


def test_the_editable_install_reads_a_base_in_a_process_that_imported_only_mmengine(editable_wheel, tmp_path):
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path)
    python = venv / "bin" / "python"
    site = pathlib.Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             cwd=tmp_path).stdout.strip())
    # Borrow mmengine from this interpreter by a path line: that folder's own .pth files (this .venv's install and
    # hook) do not run; the hook comes only from the editable wheel.
    (site / "borrowed_site_packages.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--ignore-installed", "--prefix",
          venv, editable_wheel], cwd=tmp_path)
    assert (site / "rgd3d_plugin_startup.pth").read_text() == "import rgd3d_plugin_startup\n"
    (tmp_path / "my_experiment.py").write_text("_base_ = ['rgd3d_plugin::_base_/models/rgd3d_vod.py']\n")
    reference = REPO_ROOT / "configs" / "_base_" / "models" / "rgd3d_vod.py"
    result = result_line(_run([python, REPO_ROOT / "tests" / "packaging" / "startup_probe.py", "my_experiment.py",
                               reference], cwd=tmp_path).stdout)
    assert result["entry"] == "rgd3d_plugin_startup.config_provider" and result["error"] is None
    assert result["files"]["rgd3d_plugin_startup"] == str(REPO_ROOT / "rgd3d_plugin_startup.py")  # the checkout's
    assert "rgd3d_plugin" not in result["after_read"]
    assert result["user"]["model"]["type"] == result["reference"]["model"]["type"]
