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
