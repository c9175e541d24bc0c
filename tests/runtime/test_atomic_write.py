"""runtime.atomic_write: the destination holds the old content or the whole new one, never a part of it."""
import os
import stat

import pytest

from rgd3d_plugin.runtime.atomic_write import atomic_write, publish


def _listing(folder):
    return sorted(os.listdir(folder))


@pytest.mark.parametrize("content, expected", [("é\nline 2\n", "é\nline 2\n".encode("utf-8")),
                                               (b"\x00\xff raw", b"\x00\xff raw")])
def test_text_and_bytes_replace_the_file(tmp_path, content, expected):
    path = tmp_path / "out.txt"
    path.write_bytes(b"old content, longer than the new one")
    atomic_write(path, content)
    assert path.read_bytes() == expected
    assert _listing(tmp_path) == ["out.txt"]


def test_a_writer_function_gets_a_binary_file(tmp_path):
    path = tmp_path / "out.bin"
    atomic_write(str(path), lambda f: (f.write(b"ab"), f.write(b"cd")))
    assert path.read_bytes() == b"abcd"


@pytest.mark.parametrize("failure", [OSError("disk full"), KeyboardInterrupt()])
def test_a_failure_mid_write_leaves_the_old_file_and_no_temporary(tmp_path, failure):
    path = tmp_path / "result.json"
    path.write_text("old")

    def half_then_fail(f):
        f.write(b"half of the new")
        f.flush()
        assert len(_listing(tmp_path)) == 2  # the half-written temporary exists beside the destination
        raise failure

    with pytest.raises(type(failure)):
        atomic_write(path, half_then_fail)
    assert path.read_text() == "old"
    assert _listing(tmp_path) == ["result.json"]


def test_a_first_write_that_fails_creates_nothing(tmp_path):
    with pytest.raises(ValueError, match="bad frame"):
        atomic_write(tmp_path / "new.txt", lambda f: (_ for _ in ()).throw(ValueError("bad frame")))
    assert _listing(tmp_path) == []


def test_bad_content_and_missing_folder_are_refused(tmp_path):
    with pytest.raises(TypeError, match=r"new\.txt'\): content must be str, bytes or a function.*got int"):
        atomic_write(tmp_path / "new.txt", 3)
    with pytest.raises(FileNotFoundError):
        atomic_write(tmp_path / "absent" / "new.txt", "x")
    assert _listing(tmp_path) == []


def test_the_file_mode_follows_the_umask_like_open(tmp_path):
    old = os.umask(0o027)
    try:
        atomic_write(tmp_path / "atomic.txt", "x")
        with open(tmp_path / "plain.txt", "w") as f:
            f.write("x")
    finally:
        os.umask(old)
    mode = stat.S_IMODE(os.stat(tmp_path / "atomic.txt").st_mode)
    assert mode == stat.S_IMODE(os.stat(tmp_path / "plain.txt").st_mode) == 0o640


def test_publish_renames_a_written_file_over_the_old_one(tmp_path):
    written, final = tmp_path / ".epoch_2.pth.partial", tmp_path / "epoch_2.pth"
    written.write_bytes(b"new")
    final.write_bytes(b"old")
    publish(str(written), str(final))
    assert final.read_bytes() == b"new" and _listing(tmp_path) == ["epoch_2.pth"]
