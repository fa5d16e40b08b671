"""Atomic file writes: nothing holoforce writes is ever left half written.

Every file goes to a temporary file in the destination folder, is flushed and fsynced, gets
the usual mode of a new file (``mkstemp`` alone makes it 0600), then replaces the destination
with ``os.replace`` (atomic on POSIX). If anything fails on the way, the temporary file is
removed and the destination is untouched; an operating-system error (no such folder, no
permission, a read-only or special file system, a full disk) becomes an
:class:`~holoforce.exceptions.OutputPathError` naming the path.

:func:`check_writable` checks an output path *before* the work that fills it starts, without
creating anything: the nearest existing folder must be a folder, and a file must be creatable
in it.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

from .exceptions import HoloforceError, OutputPathError


def file_mode() -> int:
    """The mode a new file gets: 0o666 less the process umask (read without changing it)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    return 0o644


def check_writable(path: str | Path, *, folder: bool = False, what: str = "") -> Path:
    """Raise unless ``path`` (a file, or a folder with ``folder``) can be written; create nothing.

    Returns the path. The nearest existing ancestor must be a folder in which a file can be
    created (a probe file is made and removed at once); an existing ``path`` must be a folder
    (``folder``) or not be one (a file).

    Raises:
        OutputPathError: the path lies below a regular file, in a folder that cannot be
            written (permissions, ``/proc``, a read-only file system), or is of the wrong kind.
    """
    path = Path(path)
    what = what or ("output folder" if folder else "output file")
    if path.exists() and path.is_dir() != folder:
        kind = "a folder" if path.is_dir() else "a file"
        raise OutputPathError(f"cannot write the {what} {path}: it exists and is {kind}")
    probe = path if folder else path.parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise OutputPathError(
            f"cannot write the {what} {path}: {probe} is a file, not a folder"
        )
    try:
        fd, tmp = tempfile.mkstemp(prefix=".holoforce-probe.", dir=probe)
    except OSError as exc:
        raise OutputPathError(
            f"cannot write the {what} {path}: cannot create files in {probe} "
            f"({exc.strerror or exc})"
        ) from None
    os.close(fd)
    os.unlink(tmp)
    return path


def open_regular(path: str | Path, mode: str = "a+") -> IO:
    """Open ``path`` to read (``"r"``) or append (``"a"``, ``"a+"``: created if missing) as a
    regular file of its folder, never through a symbolic link (``O_NOFOLLOW``: a ``.lock`` or
    journal that is a link to a file elsewhere would truncate or append to that file) and
    never a FIFO or device (opened without blocking, then refused).

    Raises:
        OutputPathError: ``path`` is a symbolic link or not a regular file, or cannot be opened.
    """
    access = {"r": os.O_RDONLY, "a": os.O_WRONLY | os.O_APPEND | os.O_CREAT,
              "a+": os.O_RDWR | os.O_APPEND | os.O_CREAT}.get(mode)  # fmt: skip
    if access is None:
        raise ValueError(f"open_regular: mode must be 'r', 'a' or 'a+', got {mode!r}")
    path = Path(path)
    flags = access | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(path, flags | getattr(os, "O_CLOEXEC", 0), file_mode())
    except OSError as exc:
        if path.is_symlink():
            raise OutputPathError(
                f"refused {path}: it is a symbolic link (to {os.readlink(path)}); holoforce "
                "writes its own files only, never through a link. Remove it"
            ) from None
        raise OutputPathError(f"cannot open {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise OutputPathError(f"refused {path}: it is not a regular file (a FIFO, a device?)")
    os.set_blocking(fd, True)
    return os.fdopen(fd, mode, encoding="utf-8")


@contextlib.contextmanager
def _os_errors(path: Path) -> Iterator[None]:
    """An OSError (not already a holoforce error) as an :class:`OutputPathError` naming ``path``."""
    try:
        yield
    except HoloforceError:
        raise
    except OSError as exc:
        raise OutputPathError(f"cannot write {path}: {exc.strerror or exc}") from exc


@contextlib.contextmanager
def atomic_open(
    path: str | Path,
    mode: str = "w",
    *,
    check: Callable[[str], None] | None = None,
    encoding: str | None = "utf-8",
    newline: str | None = None,
) -> Iterator[IO]:
    """Open a temporary file that replaces ``path`` when the ``with`` block ends without error.

    Args:
        path: the destination (its folder is created if missing).
        mode: ``"w"`` (text) or ``"wb"`` (binary).
        check: called with the temporary file's name after it is written and closed, before
            the rename; raise to keep the destination as it was (e.g. "does it load?").
        encoding, newline: for text mode.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes new files: mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    fd, tmp = _temporary(path)
    try:
        kwargs = {} if mode == "wb" else {"encoding": encoding, "newline": newline}
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            with _os_errors(path):
                fh.flush()
                os.fsync(fh.fileno())
        os.chmod(tmp, file_mode())
        if check is not None:
            check(tmp)
        with _os_errors(path):
            os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def write_text(path: str | Path, text: str, *, newline: str | None = None) -> Path:
    """Write ``text`` to ``path`` atomically and return the path."""
    with atomic_open(path, "w", newline=newline) as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def atomic_path(path: str | Path) -> contextlib.AbstractContextManager[str]:
    """A temporary file *name* for writers that take a path (e.g. Parquet), renamed on success."""
    return _atomic_path(Path(path))


@contextlib.contextmanager
def _atomic_path(path: Path) -> Iterator[str]:
    fd, tmp = _temporary(path)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, file_mode())
        with _os_errors(path):
            os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _temporary(path: Path) -> tuple[int, str]:
    """A new temporary file beside ``path`` (its folder made if missing): (fd, name)."""
    with _os_errors(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        return tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
