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
from collections.abc import Iterable
from pathlib import Path

from ..atomic import write_text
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


def previous_files(folder: Path) -> list[Path]:
    """The files of the run that wrote ``folder`` before (the manifest's, else the known names),
    that are regular files directly in it."""
    manifest = folder / MANIFEST
    try:
        names = json.loads(manifest.read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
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
