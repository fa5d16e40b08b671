"""Atomic writes: the destination is replaced whole or not at all, with a normal file mode."""

import os
import stat

import pytest

from holoforce import atomic


def test_text_and_bytes_are_written_with_the_usual_mode(tmp_path):
    text_file = atomic.write_text(tmp_path / "sub" / "a.txt", "hello\n")
    data_file = atomic.write_bytes(tmp_path / "b.bin", b"\x00\x01")
    assert text_file.read_text() == "hello\n"
    assert data_file.read_bytes() == b"\x00\x01"
    for p in (text_file, data_file):
        assert stat.S_IMODE(p.stat().st_mode) == atomic.file_mode()


def test_a_failing_writer_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "keep.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic.atomic_open(path) as fh:
        fh.write("half of the new content")
        raise RuntimeError("writer failed")
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["keep.txt"]


def test_a_failing_check_keeps_the_destination(tmp_path):
    path = tmp_path / "model.urdf"

    def refuse(name):
        assert os.path.exists(name)
        raise ValueError("does not load")

    with pytest.raises(ValueError), atomic.atomic_open(path, "wb", check=refuse) as fh:
        fh.write(b"<robot/>")
    assert not path.exists()
    assert os.listdir(tmp_path) == []


def test_atomic_path_for_writers_that_take_a_name(tmp_path):
    path = tmp_path / "t.bin"
    with atomic.atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(b"abc")
        assert not path.exists()
    assert path.read_bytes() == b"abc"


def test_only_new_file_modes_are_accepted(tmp_path):
    with pytest.raises(ValueError), atomic.atomic_open(tmp_path / "x", "a"):
        pass


# --- output paths checked before the work -------------------------------------------------


@pytest.mark.parametrize("folder", [True, False])
def test_a_path_below_a_regular_file_is_refused_before_anything_is_written(tmp_path, folder):
    from holoforce.exceptions import OutputPathError

    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputPathError, match="is a file, not a folder") as info:
        atomic.check_writable(blocker / "sub" / "out", folder=folder)
    assert str(blocker) in str(info.value)
    assert isinstance(info.value, OSError)  # still an OSError for callers that catch one
    assert os.listdir(tmp_path) == ["file"]


def test_a_special_file_system_is_refused_and_a_good_path_is_left_uncreated(tmp_path):
    from holoforce.exceptions import OutputPathError

    with pytest.raises(OutputPathError, match="cannot create files in /proc"):
        atomic.check_writable("/proc/holoforce_out", folder=True)
    assert atomic.check_writable(tmp_path / "a" / "b", folder=True) == tmp_path / "a" / "b"
    assert atomic.check_writable(tmp_path / "c.html") == tmp_path / "c.html"
    assert os.listdir(tmp_path) == []  # the probe is gone, nothing was created
    (tmp_path / "d").mkdir()
    with pytest.raises(OutputPathError, match="exists and is a folder"):
        atomic.check_writable(tmp_path / "d")


def test_an_os_error_while_writing_becomes_an_output_path_error(tmp_path):
    from holoforce.exceptions import OutputPathError

    (tmp_path / "file").write_text("x")
    for target in ("/proc/holoforce_out/a.txt", tmp_path / "file" / "a.txt"):
        with pytest.raises(OutputPathError, match="cannot write"):
            atomic.write_text(target, "text")
        with pytest.raises(OutputPathError), atomic.atomic_path(target):
            pass


def test_a_file_is_synced_before_its_rename_unless_asked_not_to(tmp_path, monkeypatch):
    synced = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: synced.append(fd) or real(fd))
    with atomic.atomic_open(tmp_path / "durable.txt") as fh:
        fh.write("kept")
    assert len(synced) == 1
    with atomic.atomic_open(tmp_path / "checked.txt", sync=False) as fh:
        fh.write("rebuilt if cut")
    assert len(synced) == 1 and (tmp_path / "checked.txt").read_text() == "rebuilt if cut"
