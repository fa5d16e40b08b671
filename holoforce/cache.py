"""The per-user cache: files keyed by their content, checked when read, written atomically.

holoforce caches what it can rebuild (a perturbed copy of a URDF, a compiled library): never
in a shared temporary folder, and never trusted by its name alone.

* **Where**: ``$HOLOFORCE_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/holoforce``, else
  ``~/.cache/holoforce`` (:func:`cache_dir`), one folder per kind of entry
  (:func:`path_for`). The folders are created with mode 0700; an existing one must belong to
  this user and not be a symbolic link (else :class:`~holoforce.exceptions.CacheError` names
  it and the variable that moves the cache).
* **Keyed and checked**: an entry is named by a hash (:func:`content_key`, SHA-256), either
  of its own bytes (a perturbed URDF) or of what it is built from (a compiled library); in the
  second case :func:`write` stores the bytes' SHA-256 beside it (``NAME.sha256``).
  :func:`read` returns the bytes only if their hash is the expected one.
* **Rebuilt, with a note**: an entry that is a symbolic link, not a regular file, owned by
  another user, or whose bytes do not match is removed and reported (a ``holoforce.cache``
  warning: ``note``/``warning`` on the command line); the caller builds it again.
* **Atomic**: :func:`write` goes through :mod:`holoforce.atomic` (temporary file, rename), so
  concurrent sweeps writing the same entry never see half a file. Without ``fsync``: an entry
  is checked when read, so one that a crash of the machine cut short is found and rebuilt, and
  a sweep writing a perturbed URDF per case does not wait for the disk each time.
"""

from __future__ import annotations

import hashlib
import logging
import os
import stat
from collections.abc import Callable
from pathlib import Path

from .atomic import atomic_open
from .exceptions import CacheError

LOGGER = logging.getLogger(__name__)

#: The environment variable that moves the cache (any folder this user owns).
CACHE_ENV = "HOLOFORCE_CACHE_DIR"

#: Suffix of the file that holds an entry's SHA-256 when its name is not that hash.
DIGEST_SUFFIX = ".sha256"


def cache_dir() -> Path:
    """The cache's root folder (created 0700; see the module docstring).

    Raises:
        CacheError: it is a symbolic link, not a folder, or another user's.
    """
    override = os.environ.get(CACHE_ENV)
    if override:
        root = Path(override).expanduser()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        root = (Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache")
        root = root / "holoforce"
    return _private_folder(root)


def path_for(kind: str, key: str, suffix: str = "") -> Path:
    """The path of the entry ``key`` (a hash) of ``kind`` (``"perturbed_urdf"``,
    ``"expr"``...), in a 0700 folder of its own; the entry itself is not read or made."""
    for name, value in (("kind", kind), ("key", key)):
        if not value or value != Path(value).name or value in (".", ".."):
            raise CacheError(f"a cache {name} must be one plain name, got {value!r}")
    return _private_folder(cache_dir() / kind) / f"{key}{suffix}"


def content_key(data: bytes) -> str:
    """The SHA-256 of ``data`` (hex): the key of an entry named by its content."""
    return hashlib.sha256(data).hexdigest()


def read(path: str | Path, digest: str | None = None) -> bytes | None:
    """The bytes of a cache entry if it is sound, else ``None`` (the caller rebuilds it).

    Args:
        path: the entry (:func:`path_for`).
        digest: the SHA-256 its bytes must have (an entry named by its content); default:
            the one :func:`write` stored beside it.

    An entry that is a symbolic link, not a regular file, another user's, or whose bytes do
    not have the expected hash is removed with a note.
    """
    path = Path(path)
    try:
        info = path.lstat()
    except FileNotFoundError:
        return None
    problem = _entry_problem(path, info)
    if problem is None:
        expected = digest if digest is not None else _stored_digest(path)
        data = path.read_bytes()
        if expected is None:
            problem = f"it has no {DIGEST_SUFFIX} record of its content"
        elif content_key(data) != expected:
            problem = "its content does not match its hash (edited or damaged)"
        else:
            return data
    LOGGER.warning("cache entry %s is rebuilt: %s", path, problem)
    _remove(path)
    return None


def verified(path: str | Path, digest: str | None = None) -> Path | None:
    """``path`` if its entry is sound (:func:`read`), else ``None``: for an entry used by its
    path (a compiled library handed to ``ctypes.CDLL``)."""
    return Path(path) if read(path, digest) is not None else None


def write(
    path: str | Path, data: bytes, *, check: Callable[[str], None] | None = None,
    record: bool = True,
) -> Path:  # fmt: skip
    """Write a cache entry atomically and return its path.

    Args:
        path: the entry (:func:`path_for`).
        data: its bytes.
        check: called with the temporary file's name before the rename (raise to keep the
            entry out of the cache: e.g. "does it load?").
        record: also store the bytes' SHA-256 in ``NAME.sha256`` (for :func:`read` without a
            ``digest``); an entry named by its content needs none.
    """
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        _remove(path)
    if record:
        with atomic_open(path.with_name(path.name + DIGEST_SUFFIX), "w", sync=False) as fh:
            fh.write(content_key(data) + "\n")
    with atomic_open(path, "wb", check=check, sync=False) as fh:
        fh.write(data)
    return path


def _private_folder(folder: Path) -> Path:
    """``folder``, created 0700 if missing; refused if it is a link or another user's."""
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = folder.lstat()
    except OSError as exc:
        raise CacheError(
            f"cannot use the cache folder {folder}: {exc.strerror or exc}; set {CACHE_ENV} to "
            "a folder of yours"
        ) from None
    if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
        what = "a symbolic link" if stat.S_ISLNK(info.st_mode) else "not a folder"
        raise CacheError(
            f"the cache folder {folder} is {what}: refused; remove it, or set {CACHE_ENV} to "
            "a folder of yours"
        )
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        raise CacheError(
            f"the cache folder {folder} belongs to another user (uid {info.st_uid}): refused; "
            f"set {CACHE_ENV} to a folder of yours"
        )
    if info.st_mode & 0o077:
        folder.chmod(0o700)  # ours: others may not read or plant entries
    return folder


def _entry_problem(path: Path, info: os.stat_result) -> str | None:
    if stat.S_ISLNK(info.st_mode):
        return f"it is a symbolic link (to {os.readlink(path)})"
    if not stat.S_ISREG(info.st_mode):
        return "it is not a regular file"
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        return f"it belongs to another user (uid {info.st_uid})"
    return None


def _stored_digest(path: Path) -> str | None:
    record = path.with_name(path.name + DIGEST_SUFFIX)
    try:
        info = record.lstat()
    except FileNotFoundError:
        return None
    if _entry_problem(record, info) is not None or info.st_size > 1024:
        return None
    return record.read_text(encoding="utf-8", errors="replace").strip() or None


def _remove(path: Path) -> None:
    for p in (path, path.with_name(path.name + DIGEST_SUFFIX)):
        try:
            if p.is_dir() and not p.is_symlink():
                raise CacheError(f"cache entry {p} is a folder: remove it by hand")
            p.unlink()
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise CacheError(f"cannot remove the bad cache entry {p}: {exc}") from None
