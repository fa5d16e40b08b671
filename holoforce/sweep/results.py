"""The results of a sweep on disk, written as they come and resumable.

``DIR/`` holds

* ``sweep.json``: what the sweep is (scenario, its SHA-256, the varied parameters, samples,
  seed, ...). A resumed sweep must match it exactly.
* ``journal.jsonl``: one JSON line per finished case, appended, flushed and ``fsync``-ed as each
  case finishes. It is the resume index: an interrupted sweep restarts with the cases it lacks.
  A last line cut short by a crash is dropped when the sweep resumes.
* ``results.csv``: the table, one row per finished case sorted by case index, rewritten from
  the journal (temporary file, then ``os.replace``) at most once per ``interval`` seconds while
  the sweep runs, and at its end. Floats are written with ``repr`` precision, so they read back
  bit for bit.
* ``results.parquet``: the same table, when ``pyarrow`` is importable.
* ``.lock``: held (``fcntl.flock``) by the sweep that has the folder open, so that a second
  sweep on the same folder (two ``--resume`` at once) is refused instead of running every case
  twice; the kernel releases it when that sweep ends, however it ends.

Columns: ``case``, the varied parameters (by the names the user gave), ``seed``, ``status``
(``ok``/``diverged``/``failed``), ``diverged``, ``diverged_at``, ``error``, the metrics, and
``warnings``.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import time
import warnings
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from ..atomic import atomic_open, atomic_path, check_writable, open_regular
from ..exceptions import HoloforceError, OutputExistsError, ScenarioError
from .runner import CaseResult
from .spec import Case

LOCK_FILE = ".lock"
SPEC_FILE = "sweep.json"
JOURNAL_FILE = "journal.jsonl"
CSV_FILE = "results.csv"
PARQUET_FILE = "results.parquet"

#: Columns that precede the varied parameters and those that follow them, before the metrics.
HEAD = ("case",)
STATUS = ("seed", "status", "diverged", "diverged_at", "error")
TAIL = ("warnings",)

#: The files a sweep writes into its directory (``force`` removes only these).
OWN_FILES = (SPEC_FILE, JOURNAL_FILE, CSV_FILE, PARQUET_FILE, "report.md")


class SweepMismatchError(ScenarioError):
    """``--resume`` on a directory that holds a different sweep."""


class SweepBusyError(HoloforceError):
    """Another sweep has the directory open (its lock is held)."""


def lock_folder(folder: Path):
    """An open file holding an exclusive lock on ``folder/.lock`` (close it to release).

    Raises:
        SweepBusyError: another process holds it (the message gives its pid).
    """
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        return None
    path = folder / LOCK_FILE
    fh = open_regular(path, "a+")  # held while the sweep runs; never a symbolic link
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        holder = fh.read().strip() or "?"
        fh.close()
        raise SweepBusyError(
            f"{folder} is in use by another holoforce sweep (pid {holder}); wait for it to "
            "finish, or choose another --out"
        ) from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    return fh


def changed_inputs(old, new) -> list[str]:
    """The input files (``{path: sha256}`` of ``sweep.json``) that differ, described."""
    old = old if isinstance(old, Mapping) else {}
    new = new if isinstance(new, Mapping) else {}
    found = []
    for path in sorted(set(old) | set(new)):
        if path not in old:
            found.append(f"{path} is new")
        elif path not in new:
            found.append(f"{path} is no longer used")
        elif old[path] != new[path]:
            found.append(f"{path} was edited" if new[path] != "missing" else f"{path} is gone")
    return found


def make_row(case: Case, result: CaseResult) -> dict:
    """The table row of one finished case."""
    row = {"case": case.index, **case.params}
    row.update(
        seed=case.seed,
        status=result.status,
        diverged=result.diverged,
        diverged_at=result.diverged_at,
        error=result.error,
    )
    for name, value in result.metrics.items():
        row[f"metric.{name}" if name in row or name in TAIL else name] = value
    row["warnings"] = result.warnings
    return row


def columns_of(rows: Iterable[Mapping], params: Iterable[str]) -> list[str]:
    """The table's columns: fixed ones first, then metrics in order of first appearance."""
    fixed = [*HEAD, *params, *STATUS]
    seen = dict.fromkeys(fixed)
    for row in rows:
        for name in row:
            if name not in TAIL:
                seen.setdefault(name)
    return [*seen, *TAIL]


# --- atomic files -------------------------------------------------------------------------


def atomic_write(path: Path, write: Callable[[io.TextIOBase], None]) -> None:
    """Write a text file through a temporary file in the same folder, then ``os.replace``."""
    with atomic_open(path, "w", newline="") as f:
        write(f)


def write_csv(path: Path, rows: list[Mapping], columns: list[str]) -> None:
    """The table as CSV, atomically; floats with ``repr`` precision, missing values empty."""

    def write(f):
        writer = csv.DictWriter(f, fieldnames=columns, restval="", lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _csv_value(v) for k, v in row.items()})

    atomic_write(path, write)


def _csv_value(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    return value


def read_csv(path: str | Path) -> list[dict]:
    """A ``results.csv`` back as rows of Python values (numbers, booleans, ``None``, text)."""
    with open(path, newline="", encoding="utf-8") as f:
        return [{k: _parse_cell(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _parse_cell(text: str):
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def write_parquet(path: Path, rows: list[Mapping], columns: list[str]) -> bool:
    """The table as Parquet if pyarrow (the ``dask`` extra) is installed (atomically); True if
    written. Without pyarrow the CSV is the table and nothing is written here."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ModuleNotFoundError as exc:
        if exc.name != "pyarrow":
            raise  # pyarrow is there but broken: say so
        return False
    data = {c: [_parquet_value(row.get(c)) for row in rows] for c in columns}
    try:
        table = pa.table(data)
    except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed kinds in a column: fall back to text
        table = pa.table(
            {c: [None if v is None else str(v) for v in values] for c, values in data.items()}
        )
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return True


def _parquet_value(value):
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value) if abs(value) >= 2**63 else value
    return value


# --- the store ----------------------------------------------------------------------------


class ResultStore:
    """The directory of one sweep: its description, journal and tables.

    Open it with :meth:`open`; :meth:`add` each finished case; :meth:`close` at the end (or use
    it as a context manager).

    Args:
        directory: the sweep's folder.
        params: the varied parameters, in order (the table's columns after ``case``).
        interval: the least number of seconds between two rewrites of ``results.csv`` while the
            sweep runs (0: after every case).
    """

    def __init__(self, directory: str | Path, params: Iterable[str], *, interval: float = 1.0):
        self.directory = Path(directory)
        self.params = list(params)
        self.interval = float(interval)
        self._rows: dict[int, dict] = {}
        self._journal = None
        self._lock = None
        self._last_write = -float("inf")
        self._dirty = False

    # --- opening ----------------------------------------------------------------------------

    @classmethod
    def open(
        cls,
        directory: str | Path,
        description: Mapping,
        params: Iterable[str],
        *,
        resume: bool = False,
        force: bool = False,
        interval: float = 1.0,
    ) -> ResultStore:
        """Create the sweep's folder, or reopen it to resume.

        Raises:
            OutputExistsError: the folder holds files and neither ``resume`` nor ``force``.
            SweepMismatchError: ``resume`` on a folder that holds another sweep.
        """
        store = cls(directory, params, interval=interval)
        folder = store.directory
        description = json.loads(json.dumps(description))  # as it will read back
        if folder.exists() and not folder.is_dir():
            raise OutputExistsError(f"{folder} exists and is not a directory")
        check_writable(folder, folder=True, what="sweep folder")
        new = not folder.exists()
        folder.mkdir(parents=True, exist_ok=True)
        store._lock = lock_folder(folder)
        try:
            store._prepare(description, resume=resume, force=force, new=new)
        except BaseException:
            store._release()
            raise
        store._journal = open_regular(folder / JOURNAL_FILE, "a")
        return store

    def _prepare(self, description: Mapping, *, resume: bool, force: bool, new: bool) -> None:
        folder = self.directory
        spec_path = folder / SPEC_FILE
        if force:
            self._remove_own_files()
        elif resume and spec_path.exists():
            self._check_description(self._read_description(spec_path), description)
            self._load_journal()
        elif not new and not self._unused() and any(p.name != LOCK_FILE for p in folder.iterdir()):
            what = "a sweep" if spec_path.exists() else "files"
            raise OutputExistsError(
                f"{folder} already holds {what}: add --resume to continue it, --force to start "
                "over, or choose another --out"
            )
        atomic_write(spec_path, lambda f: f.write(json.dumps(description, indent=2) + "\n"))

    def _read_description(self, path: Path) -> dict:
        """The folder's ``sweep.json``: a regular file of at most 10 MB holding a JSON table
        (never a FIFO, a link's target, or a nesting that recurses without end)."""
        try:
            if path.lstat().st_size > 10_000_000:
                raise ValueError("larger than 10 MB")
            with open_regular(path, "r") as fh:
                old = json.loads(fh.read())
        except (OSError, ValueError, RecursionError) as exc:
            raise SweepMismatchError(
                f"{path} is not a sweep description ({exc}): use --force to start the folder "
                "over, or another --out"
            ) from None
        if not isinstance(old, dict):
            raise SweepMismatchError(f"{path} is not a sweep description (not a JSON table)")
        return old

    def _unused(self) -> bool:
        """True if the folder holds only a sweep that finished no case (an engine that did not
        start, a Ctrl-C before the first result): it is started over without --force."""
        journal = self.directory / JOURNAL_FILE
        names = {p.name for p in self.directory.iterdir()}
        own = names <= {*OWN_FILES, LOCK_FILE}
        return own and SPEC_FILE in names and (not journal.exists() or journal.stat().st_size == 0)

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.close()  # closing the file releases the lock
            self._lock = None

    def _remove_own_files(self) -> None:
        for name in OWN_FILES:
            with contextlib.suppress(FileNotFoundError):
                (self.directory / name).unlink()

    def _check_description(self, old: Mapping, new: Mapping) -> None:
        if old == new:
            return
        changed = changed_inputs(old.get("inputs_sha256"), new.get("inputs_sha256"))
        if changed:
            raise SweepMismatchError(
                f"{self.directory}: an input of the sweep changed since its cases ran: "
                f"{'; '.join(changed)}. Resuming would mix results of the old and the new "
                "file: use --force to start over, or another --out"
            )
        keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        diffs = "; ".join(f"{k}: {old.get(k)!r} there, {new.get(k)!r} now" for k in keys)
        raise SweepMismatchError(
            f"{self.directory} holds a different sweep ({diffs}); resume it with the same "
            "arguments, or use --force or another --out"
        )

    def _load_journal(self) -> None:
        path = self.directory / JOURNAL_FILE
        if not path.exists() and not path.is_symlink():
            return
        good, dropped = [], 0
        with open_regular(path, "r") as fh:  # never a symbolic link's target
            text = fh.read()
        for line in text.splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                dropped += 1
                continue
            if not isinstance(row, dict) or not isinstance(row.get("case"), int):
                dropped += 1
                continue
            good.append(line)
            self._rows[row["case"]] = row
        if dropped:
            warnings.warn(
                f"{path}: dropped {dropped} unreadable line(s) (a write cut short); those cases "
                "run again",
                stacklevel=3,
            )
        atomic_write(path, lambda f: f.write("".join(f"{line}\n" for line in good)))

    # --- writing ----------------------------------------------------------------------------

    @property
    def done(self) -> set[int]:
        """Indices of the cases already finished."""
        return set(self._rows)

    def rows(self) -> list[dict]:
        """Finished rows, sorted by case index."""
        return [self._rows[i] for i in sorted(self._rows)]

    def columns(self) -> list[str]:
        return columns_of(self.rows(), self.params)

    def add(self, case: Case, result: CaseResult) -> dict:
        """Record a finished case: journal first (durable), then the CSV when it is due."""
        if self._journal is None:
            raise RuntimeError("the result store is closed")
        row = make_row(case, result)
        self._journal.write(json.dumps(row, allow_nan=True) + "\n")
        self._journal.flush()
        os.fsync(self._journal.fileno())
        self._rows[case.index] = row
        self._dirty = True
        if time.monotonic() - self._last_write >= self.interval:
            self.write_tables(parquet=False)
        return row

    def write_tables(self, *, parquet: bool = True) -> None:
        """Rewrite ``results.csv`` (and ``results.parquet`` if asked and possible)."""
        rows, columns = self.rows(), self.columns()
        write_csv(self.directory / CSV_FILE, rows, columns)
        if parquet:
            write_parquet(self.directory / PARQUET_FILE, rows, columns)
        self._last_write = time.monotonic()
        self._dirty = False

    def close(self) -> None:
        """Write the final tables and close the journal."""
        if self._journal is not None:
            try:
                self.write_tables(parquet=True)
            finally:
                self._journal.close()
                self._journal = None
                self._release()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
