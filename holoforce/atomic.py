"""Atomic file writes: nothing holoforce writes is ever left half written.

Every file goes to a temporary file in the destination folder, is flushed and fsynced (but a
cache entry, checked when read: ``sync=False``), gets the usual mode of a new file
(``mkstemp`` alone makes it 0600), then replaces the destination with ``os.replace`` (atomic
on POSIX). If anything fails on the way, the temporary file is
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
import shutil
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
    what = what or ("output folder" if folder else "output file")
    path = check_names(Path(path), what=what)
    if path.is_symlink() and not path.exists():
        raise OutputPathError(
            f"cannot write the {what} {path}: it is a symbolic link to {os.readlink(path)}, "
            "which does not exist"
        )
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
    _check_path_length(path, probe, what)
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


#: The longest file name (bytes) of the usual file systems (``NAME_MAX``).
NAME_MAX = 255


def check_names(path: Path, *, what: str = "output") -> Path:
    """Refuse a path with a component longer than :data:`NAME_MAX` bytes (the file system
    would refuse the first file written in it, after the work); return ``path``."""
    longest = max(path.parts, key=lambda p: len(os.fsencode(p)), default="")
    size = len(os.fsencode(longest))
    if size > NAME_MAX:
        raise OutputPathError(
            f"cannot write the {what} {str(path)[:80]}...: the name {longest[:40]}... is "
            f"{size} bytes long, more than the {NAME_MAX} a file name may have; choose a "
            "shorter --out (or scenario.name)"
        )
    return path


def _check_path_length(path: Path, probe: Path, what: str) -> None:
    """The whole path within the file system's ``PATH_MAX``, with room for the files in it."""
    try:
        path_max = os.pathconf(probe, "PC_PATH_MAX")
    except (OSError, ValueError, AttributeError):
        path_max = 4096
    if len(os.fsencode(str(path.absolute()))) + 64 > path_max:  # room for the files in it
        raise OutputPathError(
            f"cannot write the {what}: its path is too long for this file system "
            f"({len(str(path.absolute()))} characters, at most {path_max})"
        )


def check_free_space(folder: str | Path, needed: int, *, what: str = "the run's log") -> None:
    """Raise unless the file system of ``folder`` (or its nearest existing ancestor) has
    ``needed`` bytes free, and a margin (a tenth more, and 10 MB for the plots).

    Raises:
        OutputPathError: with the bytes needed and free, before the work that fills it.
    """
    probe = Path(folder)
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        free = shutil.disk_usage(probe).free
    except OSError:
        return  # unknown: the write itself will say
    wanted = int(needed * 1.1) + 10_000_000
    if free < wanted:
        raise OutputPathError(
            f"not enough free disk space for {what} in {folder}: about {wanted / 1e6:.4g} MB "
            f"needed, {free / 1e6:.4g} MB free; free some space, choose another --out, or log "
            "less (simulation.log_every)"
        )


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
    sync: bool = True,
) -> Iterator[IO]:
    """Open a temporary file that replaces ``path`` when the ``with`` block ends without error.

    Args:
        path: the destination (its folder is created if missing).
        mode: ``"w"`` (text) or ``"wb"`` (binary).
        check: called with the temporary file's name after it is written and closed, before
            the rename; raise to keep the destination as it was (e.g. "does it load?").
        encoding, newline: for text mode.
        sync: ``fsync`` the file before the rename (default), so that a crash of the machine
            leaves the old file or the new one; ``False`` for a file checked when read (a
            cache entry, :mod:`holoforce.cache`): a crash may leave it cut short, and its
            reader finds that and makes it again. Other processes never see half a file
            either way.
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
                if sync:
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
