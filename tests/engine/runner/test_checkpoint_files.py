"""Checkpoint files of a run: publishing a finished one over the old, and which one a resume picks."""
import os

from rgd3d_plugin.engine.runner.checkpoint_files import find_resumable_checkpoint, partial_name
from rgd3d_plugin.runtime.atomic_write import publish


def test_publish_replaces_atomically(tmp_path):
    final = tmp_path / "epoch_2.pth"
    final.write_bytes(b"old")
    partial = tmp_path / partial_name("epoch_2.pth")
    partial.write_bytes(b"new")
    assert not partial.name.endswith(".pth")  # never mistaken for a checkpoint
    publish(str(partial), str(final))
    assert final.read_bytes() == b"new" and not partial.exists()


def test_resumable_checkpoint_prefers_record_then_newest(tmp_path):
    assert find_resumable_checkpoint(str(tmp_path)) is None
    for i, name in enumerate(["epoch_1.pth", "epoch_2.pth", ".epoch_3.pth.partial", "best_x.pth"]):
        (tmp_path / name).write_bytes(b"x")
        os.utime(tmp_path / name, (1000 + i, 1000 + i))
    (tmp_path / "last_checkpoint").write_text(str(tmp_path / "epoch_1.pth"))
    assert find_resumable_checkpoint(str(tmp_path)) == str(tmp_path / "epoch_1.pth")
    # A record truncated by a kill, or naming a file that is gone: newest epoch_/iter_ file wins.
    (tmp_path / "last_checkpoint").write_text(str(tmp_path / "epo"))
    assert find_resumable_checkpoint(str(tmp_path)) == str(tmp_path / "epoch_2.pth")
    (tmp_path / "last_checkpoint").write_text("")
    assert find_resumable_checkpoint(str(tmp_path)) == str(tmp_path / "epoch_2.pth")
