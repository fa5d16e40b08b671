"""The per-user cache: a private folder, entries keyed by content and checked when read."""

import logging
import os
import stat

import pytest

from holoforce import cache
from holoforce.exceptions import CacheError


@pytest.fixture
def root(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "c"))
    return tmp_path / "c"


def test_the_folder_follows_the_variables(tmp_path, monkeypatch):
    monkeypatch.delenv(cache.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "holoforce"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.cache_dir() == tmp_path / "home" / ".cache" / "holoforce"
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "mine"))
    assert cache.cache_dir() == tmp_path / "mine"


def test_folders_are_private(root):
    path = cache.path_for("expr", "abc", ".so")
    assert path == root / "expr" / "abc.so" and not path.exists()
    for folder in (root, root / "expr"):
        assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    (root / "expr").chmod(0o777)
    cache.path_for("expr", "abc")
    assert stat.S_IMODE((root / "expr").stat().st_mode) == 0o700


def test_a_symlinked_cache_folder_is_refused(tmp_path, root):
    (tmp_path / "elsewhere").mkdir()
    root.symlink_to(tmp_path / "elsewhere")
    with pytest.raises(CacheError, match=r"is a symbolic link.*HOLOFORCE_CACHE_DIR"):
        cache.path_for("expr", "abc")


@pytest.mark.parametrize("bad", ["", ".", "..", "a/b"])
def test_keys_are_plain_names(root, bad):
    with pytest.raises(CacheError, match="one plain name"):
        cache.path_for("expr", bad)


def test_an_entry_reads_back_and_a_tampered_one_is_rebuilt_with_a_note(root, caplog):
    path = cache.path_for("expr", "k1", ".so")
    cache.write(path, b"library bytes")
    assert cache.read(path) == b"library bytes" and cache.verified(path) == path
    path.write_bytes(b"library bytes, edited")
    with caplog.at_level(logging.WARNING, logger="holoforce.cache"):
        assert cache.read(path) is None
    assert "does not match its hash" in caplog.text and not path.exists()


def test_an_entry_named_by_its_content_is_checked_against_its_name(root, caplog):
    data = b"<robot/>"
    key = cache.content_key(data)
    path = cache.path_for("perturbed_urdf", key, ".urdf")
    cache.write(path, data, record=False)
    assert cache.read(path, key) == data
    path.write_bytes(b"<robot name='x'/>")
    with caplog.at_level(logging.WARNING, logger="holoforce.cache"):
        assert cache.read(path, key) is None
    assert "rebuilt" in caplog.text


def test_a_symlinked_entry_is_rebuilt_and_its_target_untouched(tmp_path, root, caplog):
    target = tmp_path / "target.so"
    target.write_bytes(b"x")
    path = cache.path_for("expr", "k2", ".so")
    path.symlink_to(target)
    with caplog.at_level(logging.WARNING, logger="holoforce.cache"):
        assert cache.read(path, cache.content_key(b"x")) is None
    assert "symbolic link" in caplog.text and not path.is_symlink()
    cache.write(path, b"y")
    assert target.read_bytes() == b"x" and cache.read(path) == b"y"


def test_a_foreign_entry_is_rebuilt(root, monkeypatch, caplog):
    path = cache.path_for("expr", "k3")
    cache.write(path, b"z")
    real = os.getuid()
    monkeypatch.setattr(os, "getuid", lambda: real + 1)  # as if another user wrote it
    with caplog.at_level(logging.WARNING, logger="holoforce.cache"):
        assert cache.read(path) is None
    assert "belongs to another user" in caplog.text


@pytest.mark.parametrize("record", [True, False])
def test_an_entry_is_written_without_waiting_for_the_disk_and_a_cut_one_is_rebuilt(
    root, monkeypatch, caplog, record
):
    """No fsync: an entry a crash cut short (here: emptied) is found when read, and rebuilt."""
    synced = []
    monkeypatch.setattr(os, "fsync", lambda fd: synced.append(fd))
    data = b"<robot name='a'/>"
    key = cache.content_key(data)
    path = cache.path_for("perturbed_urdf", key, ".urdf")
    cache.write(path, data, record=record)
    assert synced == []
    assert cache.read(path, None if record else key) == data
    path.write_bytes(b"")  # what a crash before the data reached the disk may leave
    with caplog.at_level(logging.WARNING, logger="holoforce.cache"):
        assert cache.read(path, None if record else key) is None
    assert "rebuilt" in caplog.text and not path.exists()
