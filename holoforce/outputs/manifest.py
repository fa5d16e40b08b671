"""The files a run wrote into its folder, so that a forced run can remove them and only them.

``holoforce run`` writes ``DIR/.holoforce-files.json``, the names of the files of that run
(the log, the summary, the plots in their format, ``view.html``, ``report.md``). A forced run
into the same folder (``--force``) first removes the files that the manifest lists and that
are still regular files directly in ``DIR``: an older run's ``force.svg`` does not stay beside
the new ``force.png``. Nothing else is touched: not the user's own files, not folders, not
symbolic links.

A folder written before the manifest existed has none: then the files removed are those with
the names a run writes (:data:`KNOWN_FILES`), which the new run would overwrite anyway in one
format or another.
"""

from __future__ import annotations

import json
import stat
from collections.abc import Iterable
from pathlib import Path

from ..atomic import open_regular, write_text
from ..exceptions import OutputPathError
from .hooks import VIEW_HTML
from .plots import FORMATS, PAPER_FIGURES, RUN_PLOTS

#: The manifest's name in a run folder.
MANIFEST = ".holoforce-files.json"

#: The names of the files a run writes (for folders without a manifest).
KNOWN_FILES = frozenset(
    {"log.npz", "summary.json", "report.md", VIEW_HTML}
    | {f"{name}.{fmt}" for name in (*RUN_PLOTS, *PAPER_FIGURES) for fmt in FORMATS}
)


#: The largest manifest read (bytes): a list of file names.
MAX_MANIFEST_BYTES = 1_000_000


def check_manifest(folder: Path) -> None:
    """Refuse, before a run, a manifest that is not a regular file of the folder (a FIFO would
    block its reading forever, a folder or a link cannot be replaced by the new one).

    Raises:
        OutputPathError: names it and says to remove it.
    """
    manifest = folder / MANIFEST
    try:
        info = manifest.lstat()
    except (FileNotFoundError, NotADirectoryError):
        return
    if not stat.S_ISREG(info.st_mode):
        kind = "a symbolic link" if stat.S_ISLNK(info.st_mode) else (
            "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file (a FIFO?)"
        )  # fmt: skip
        raise OutputPathError(
            f"the run folder's manifest {manifest} is {kind}: holoforce writes it as a regular "
            "file; remove it, or choose another --out"
        )


def previous_files(folder: Path) -> list[Path]:
    """The files of the run that wrote ``folder`` before (the manifest's, else the known names),
    that are regular files directly in it. The manifest is read only if it is a regular file
    (never a FIFO: no wait) of at most :data:`MAX_MANIFEST_BYTES`; a corrupt one counts as
    none."""
    manifest = folder / MANIFEST
    try:
        check_manifest(folder)
        if manifest.stat().st_size > MAX_MANIFEST_BYTES:
            raise ValueError("too large")
        with open_regular(manifest, "r") as fh:
            names = json.loads(fh.read())["files"]
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        names = None
    if not isinstance(names, list):
        names = sorted(KNOWN_FILES)
    paths = [folder / name for name in names if isinstance(name, str) and _plain(name)]
    return [p for p in paths if p.is_file() and not p.is_symlink()]


def _plain(name: str) -> bool:
    """A bare file name: no folder part, not ``.``/``..``, not the manifest itself."""
    return name == Path(name).name and name not in ("", ".", "..", MANIFEST)


def remove_previous(folder: Path) -> list[Path]:
    """Remove :func:`previous_files` (for a forced run); return them."""
    removed = previous_files(folder)
    for path in removed:
        try:
            path.unlink()
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise OutputPathError(f"cannot remove the older run's {path}: {exc}") from exc
    return removed


def write_manifest(folder: Path, files: Iterable[Path]) -> Path:
    """Write the manifest of the run's ``files`` (those directly in ``folder``), atomically."""
    here = folder.resolve()
    names = sorted({Path(f).name for f in files if Path(f).parent.resolve() == here} - {MANIFEST})
    return write_text(folder / MANIFEST, json.dumps({"files": names}, indent=1) + "\n")
