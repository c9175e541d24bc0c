"""What a tool declares about its outputs (rgd3d_plugin.runtime.output_record), and what `atomic_write` adds to
it: the last file it completed, and the destination's name on a failed write."""
import errno
import os

import pytest

from rgd3d_plugin.runtime import output_record
from rgd3d_plugin.runtime.atomic_write import atomic_write
from rgd3d_plugin.runtime.output_record import declare_outputs, declared_outputs, is_storage_error, last_published


@pytest.fixture(autouse=True)
def fresh_record(monkeypatch):
    monkeypatch.setattr(output_record, "_declared", None)
    monkeypatch.setattr(output_record, "_published", None)


def test_declared_outputs_and_the_last_published_file(tmp_path):
    assert declared_outputs() is None and last_published() is None
    declare_outputs(str(tmp_path), "rerun with --resume auto", saved_last=lambda: "epoch_1.pth")
    outputs = declared_outputs()
    assert (outputs.where, outputs.how_to_continue, outputs.saved_last()) == (str(tmp_path), "rerun with "
                                                                              "--resume auto", "epoch_1.pth")
    for name in ("a.json", "b.json"):
        atomic_write(tmp_path / name, "{}")
    assert last_published() == str(tmp_path / "b.json")


def test_a_failed_write_names_the_destination_and_publishes_nothing(tmp_path):
    def full_disk(f):
        f.write(b"half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))  # what write() raises: no file name

    with pytest.raises(OSError) as failed:
        atomic_write(tmp_path / "metrics.json", full_disk)
    assert failed.value.errno == errno.ENOSPC and failed.value.filename == str(tmp_path / "metrics.json")
    assert os.listdir(tmp_path) == [] and last_published() is None


@pytest.mark.parametrize("code, storage", [(errno.ENOSPC, True), (errno.EDQUOT, True), (errno.EACCES, True),
                                           (errno.EPERM, True), (errno.EROFS, True), (errno.EIO, False),
                                           (errno.ENOENT, False)])
def test_storage_errors_are_full_disks_and_refused_writes(code, storage):
    assert is_storage_error(OSError(code, os.strerror(code))) is storage
    assert not is_storage_error(ValueError("ENOSPC"))
