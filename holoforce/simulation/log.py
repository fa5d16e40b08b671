"""The log of a simulation: arrays over time and a JSON-able ``meta`` dict, saved as npz.

Required arrays (N rows each, one per logged time):

=========== ============ ==================================================================
name        shape        meaning
=========== ============ ==================================================================
t           (N,)         time (s)
q, dq       (N, n)       true joint positions and velocities
lam         (N, m)       true constraint force λ (paper's sign: +Aᵀλ)
lam_d       (N, m)       desired force λd
q1d, dq1d   (N, n−m)     desired motion q1d, q̇1d
tau         (N, n)       joint torques applied
theta_hat   (N, r)       parameter estimate θ̂ ((N, 0) for a law without one)
e_m         (N, n−m)     motion error q1d − q1 (true q1)
s           (N, n−m)     the controller's s = Λm e_m + ė_m (as the controller computed it)
e_f         (N, m)       force-filter state e_f ((N, 0) if the law has none)
phi         (N, m)       true constraint residual φ_true(q, t)
=========== ============ ==================================================================

Any other array (``lam_meas``, a controller's ``v_a``, ...) is kept in :attr:`Log.extra`
(saved under ``extra.<name>``).

A log is also a table: :meth:`Log.columns` flattens it to one column per scalar signal
(``q[panda_joint1]``, ``theta_hat[theta1]``, ``lam[0]``), :meth:`Log.to_csv` writes them and
:meth:`Log.to_dataframe` gives a pandas DataFrame. :meth:`Log.plot` draws the run's figures
(:mod:`holoforce.outputs.plots`).
"""

from __future__ import annotations

import csv
import io
import json
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..atomic import atomic_open, write_text
from ..exceptions import LogError
from .records import RunRecords

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure
    from pandas import DataFrame

#: Arrays every log holds, in this order.
REQUIRED = (
    "t", "q", "dq", "lam", "lam_d", "q1d", "dq1d", "tau", "theta_hat", "e_m", "s", "e_f", "phi",
)  # fmt: skip
_EXTRA_PREFIX = "extra."
_META_KEY = "meta_json"

#: Limits of a log read from a file (``Log.load``; ``--max-log-mb`` of view and plot): the
#: arrays' declared size (MB), the meta's size (MB) and nesting depth, the number of arrays.
MAX_LOG_MB = 2000.0
MAX_META_MB = 10.0
MAX_META_DEPTH = 64
MAX_ARRAYS = 1000


def _starts_like_a_zip(path: Path) -> bool:
    """True if the file begins as a zip archive does (a truncated npz still does)."""
    with open(path, "rb") as fh:
        return fh.read(4) == b"PK\x03\x04"


@dataclass
class Log:
    """Time series of one run (see the module docstring for the arrays) and its ``meta``."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    lam: np.ndarray
    lam_d: np.ndarray
    q1d: np.ndarray
    dq1d: np.ndarray
    tau: np.ndarray
    theta_hat: np.ndarray
    e_m: np.ndarray
    s: np.ndarray
    e_f: np.ndarray
    phi: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    #: may a rebuild of this run import the code its scenario names? True for a log made in
    #: this process (that code has run), False for one read by :meth:`load` (a log is data)
    trust_code: bool = field(default=True, compare=False, repr=False)

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        for name in REQUIRED[1:]:
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim == 1:
                arr = arr.reshape(len(self.t), -1) if arr.size else arr.reshape(len(self.t), 0)
            setattr(self, name, arr)
        self.extra = {k: np.asarray(v) for k, v in self.extra.items()}
        self.validate()

    # --- checks and access ------------------------------------------------------------------

    def validate(self, source: str = "log") -> None:
        """Every array has one row per time; t is non-decreasing; meta is JSON-serialisable."""
        n = len(self.t)
        for name in (*REQUIRED[1:], *self.extra):
            arr = getattr(self, name) if name in REQUIRED else self.extra[name]
            if arr.ndim == 0 or arr.shape[0] != n:
                raise LogError(
                    f"{source}: array {name!r} has shape {arr.shape}, expected {n} rows "
                    f"(one per time in t)"
                )
        if n > 1 and np.any(np.diff(self.t) < 0):
            raise LogError(f"{source}: times t are not non-decreasing")
        try:
            json.dumps(self.meta)
        except (TypeError, ValueError) as exc:
            raise LogError(f"{source}: meta is not JSON-serialisable: {exc}") from None

    @property
    def records(self) -> RunRecords:
        """The typed records of the run (:class:`~holoforce.simulation.records.RunRecords`:
        the resolved law, the friction, the run, the name), read from ``meta["records"]``.

        Raises:
            LogError: records of another format.
        """
        return RunRecords.from_meta(self.meta)

    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, name: str) -> np.ndarray:
        """A required array or an extra by name."""
        if name in REQUIRED:
            return getattr(self, name)
        try:
            return self.extra[name]
        except KeyError:
            raise LogError(
                f"the log has no array {name!r}; it has {[*REQUIRED, *sorted(self.extra)]}"
            ) from None

    @property
    def names(self) -> list[str]:
        """Names of every array (required first, then extras)."""
        return [*REQUIRED, *sorted(self.extra)]

    @property
    def lam_error(self) -> np.ndarray:
        """λ̃ = λd − λ (N, m)."""
        return self.lam_d - self.lam

    def truncated(self, rows: int) -> Log:
        """The first ``rows`` rows (e.g. a partial log up to a divergence)."""
        arrays = {name: getattr(self, name)[:rows] for name in REQUIRED}
        return Log(**arrays, extra={k: v[:rows] for k, v in self.extra.items()},
                   meta=dict(self.meta), trust_code=self.trust_code)

    # --- as a table -------------------------------------------------------------------------

    def columns(self) -> dict[str, np.ndarray]:
        """One column per scalar signal, in :attr:`names` order, ``t`` first.

        A column is named ``name[label]``: the joint names of ``meta["joint_names"]`` for the
        n-wide arrays ``q``, ``dq``, ``tau``, the parameter names of
        ``meta["robot"]["parameter_names"]`` for ``theta_hat``, else the index (``lam[0]``).
        """
        labels = _column_labels(self.meta)
        table = {"t": self.t}
        for name in self.names[1:]:
            arr = np.asarray(self[name])
            flat = arr.reshape(len(self.t), -1)
            given = labels.get(name, ())
            keys = given if len(given) == flat.shape[1] else range(flat.shape[1])
            table.update({f"{name}[{k}]": flat[:, i] for i, k in enumerate(keys)})
        return table

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`columns` as a CSV file (a header row, then one row per time), atomically."""
        table = self.columns()
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(table)
        writer.writerows(zip(*(col.tolist() for col in table.values()), strict=True))
        return write_text(path, buffer.getvalue(), newline="")

    def to_dataframe(self) -> DataFrame:
        """:meth:`columns` as a pandas DataFrame indexed by ``t``.

        Raises:
            LogError: pandas is not installed (``pip install pandas``; :meth:`to_csv` needs
                nothing).
        """
        try:
            import pandas
        except ImportError:
            raise LogError(
                "Log.to_dataframe needs pandas, which is not installed: pip install pandas "
                "(or use Log.to_csv(path), which needs nothing)"
            ) from None
        table = self.columns()
        return pandas.DataFrame(table).set_index("t")

    # --- figures ----------------------------------------------------------------------------

    def plot(self, which: str | Sequence[str] | None = None) -> Figure | dict[str, Figure]:
        """The run's figures (:func:`holoforce.outputs.plots.run_figures`).

        Args:
            which: one figure name (``"tracking"``, ``"force"``, ``"estimates"``,
                ``"torques"``, ``"residual"``, or one of the paper's ``"fig2_position"`` ...
                ``"fig6_torques"``) for that figure, a list of names, or ``None`` for the five
                run figures.

        Returns:
            A matplotlib Figure for one name, else a dict name → Figure (in a notebook, a
            figure shows itself as the cell's value).
        """
        # the one upward import of this layer, by design (tests/test_architecture.py): the
        # figures live in outputs; a log only forwards to them, on call
        from ..outputs.plots import run_figures

        if isinstance(which, str):
            return run_figures(self, [which])[which]
        return run_figures(self, which)

    # --- files ------------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write ``path`` (npz) atomically: a temporary file in the same folder, then rename."""
        path = Path(path)
        arrays = {name: getattr(self, name) for name in REQUIRED}
        arrays.update({_EXTRA_PREFIX + k: v for k, v in self.extra.items()})
        arrays[_META_KEY] = np.array(json.dumps(self.meta))
        with atomic_open(path, "wb") as fh:
            np.savez(fh, **arrays)
        return path

    @classmethod
    def load(
        cls,
        path: str | Path,
        *,
        trust_code: bool = False,
        max_mb: float = MAX_LOG_MB,
        max_meta_mb: float = MAX_META_MB,
    ) -> Log:
        """Read a log written by :meth:`save`; a missing, truncated or inconsistent file raises
        :class:`LogError`.

        A log is data, read within bounds before anything is decompressed
        (:func:`check_archive`): its arrays' declared shapes × dtypes at most ``max_mb`` MB in
        all, its ``meta`` at most ``max_meta_mb`` MB and :data:`MAX_META_DEPTH` levels deep,
        plain numbers only (no pickles). ``trust_code``: may a rebuild of the run import the
        code its scenario names (:meth:`holoforce.scenario.Scenario.from_log`)?
        """
        path = Path(path)
        if not path.is_file():
            raise LogError(f"log file not found: {path}")
        if not zipfile.is_zipfile(path) and not _starts_like_a_zip(path):
            raise LogError(
                f"{path}: not a log: a log is the .npz file (a zip archive) that holoforce run "
                "writes as DIR/log.npz"
            )
        check_archive(path, max_mb=max_mb, max_meta_mb=max_meta_mb)
        try:
            with np.load(path, allow_pickle=False) as data:
                contents = {k: data[k] for k in data.files}
        except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
            raise LogError(
                f"{path}: not a readable log (truncated or corrupt npz): {exc}"
            ) from None
        missing = [n for n in (*REQUIRED, _META_KEY) if n not in contents]
        if missing:
            raise LogError(f"{path}: missing arrays {missing}; a log needs {list(REQUIRED)}")
        meta = _read_meta(path, contents.pop(_META_KEY))
        extra = {k[len(_EXTRA_PREFIX):]: v for k, v in contents.items()
                 if k.startswith(_EXTRA_PREFIX)}
        unknown = [k for k in contents if k not in REQUIRED and not k.startswith(_EXTRA_PREFIX)]
        if unknown:
            raise LogError(f"{path}: unexpected arrays {unknown}")
        try:
            RunRecords.from_meta(meta)  # a log of another records format is refused here
            arrays = {n: contents[n] for n in REQUIRED}
            return cls(**arrays, extra=extra, meta=meta, trust_code=trust_code)
        except LogError as exc:
            raise LogError(f"{path}: {exc}") from None


def check_archive(path: Path, *, max_mb: float = MAX_LOG_MB, max_meta_mb: float = MAX_META_MB):
    """Refuse a log whose arrays would not fit the limits, from its zip directory and the
    ``.npy`` headers alone (nothing is decompressed but the headers): too many members, a
    member whose declared size, or whose shape × dtype, passes the limit (a zip bomb, a
    header that declares 10¹³ floats), a dtype that is not a plain number or string.

    Raises:
        LogError: names the member, its size and the limit.
    """
    limit = max_mb * 1e6
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
            if len(members) > MAX_ARRAYS:
                raise LogError(f"{path}: {len(members)} arrays; a log has at most {MAX_ARRAYS}")
            total = 0
            for info in members:
                name = info.filename.removesuffix(".npy")
                cap = max_meta_mb * 1e6 if name == _META_KEY else limit
                size = info.file_size  # the zip's own record first (a bomb), then the header
                if size <= cap:
                    size = max(size, _declared_bytes(archive, info, path))
                if size > cap:
                    what = "meta" if name == _META_KEY else f"array {name!r}"
                    key = "max_meta_mb" if name == _META_KEY else "max_mb (--max-log-mb)"
                    raise LogError(
                        f"{path}: {what} declares {size / 1e6:.4g} MB, more than the "
                        f"{cap / 1e6:g} MB a log may hold ({key}): refused before reading it"
                    )
                total += size
            if total > limit + max_meta_mb * 1e6:
                raise LogError(
                    f"{path}: its arrays declare {total / 1e6:.4g} MB in all, more than "
                    f"{max_mb:g} MB (--max-log-mb): refused before reading them"
                )
    except zipfile.BadZipFile as exc:
        raise LogError(f"{path}: not a readable log (truncated or corrupt npz): {exc}") from None


def _declared_bytes(archive: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path) -> int:
    """shape × itemsize of an ``.npy`` member, from its header only."""
    try:
        with archive.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            read = (
                np.lib.format.read_array_header_1_0 if version == (1, 0)
                else np.lib.format.read_array_header_2_0
            )  # fmt: skip
            shape, _, dtype = read(fh)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise LogError(f"{path}: array {info.filename!r} has no readable header: {exc}") from None
    if dtype.hasobject or dtype.kind not in "biufcUS":
        raise LogError(f"{path}: array {info.filename!r} has dtype {dtype}, not a number")
    count = 1
    for n in shape:
        count *= int(n)
    return count * dtype.itemsize


def _read_meta(path: Path, raw) -> dict:
    """The log's meta (JSON), at most :data:`MAX_META_DEPTH` levels deep."""
    text = str(raw)
    depth = _nesting(text)
    if depth > MAX_META_DEPTH:
        raise LogError(
            f"{path}: meta is nested {depth} levels deep (at most {MAX_META_DEPTH}): refused"
        )
    try:
        meta = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise LogError(f"{path}: meta is not valid JSON: {exc}") from None
    if not isinstance(meta, dict):
        raise LogError(f"{path}: meta is a {type(meta).__name__}, not a JSON object")
    return meta


def _nesting(text: str) -> int:
    """The deepest nesting of ``[``/``{`` in a JSON text, strings skipped."""
    import re

    bare = re.sub(r'"(?:[^"\\]|\\.)*"', '""', text)
    depth = deepest = 0
    for char in re.sub(r"[^\[\]{}]", "", bare):
        depth += 1 if char in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


def _column_labels(meta: dict) -> dict[str, Sequence[str]]:
    """Column labels given by a log's meta: joint names and parameter names."""
    robot = meta.get("robot") if isinstance(meta.get("robot"), dict) else {}
    joints = meta.get("joint_names") or robot.get("joint_names") or ()
    params = robot.get("parameter_names") or ()
    return {"q": joints, "dq": joints, "tau": joints, "theta_hat": params}


class LogRecorder:
    """Rows appended one at a time into preallocated arrays (grown by doubling)."""

    def __init__(self, capacity: int = 1024) -> None:
        self._capacity = max(int(capacity), 1)
        self._arrays: dict[str, np.ndarray] = {}
        self.rows = 0

    def append(self, row: dict[str, np.ndarray | float]) -> None:
        if not self._arrays:
            for k, v in row.items():
                v = np.asarray(v, dtype=float)
                self._arrays[k] = np.empty((self._capacity, *v.shape))
        elif self.rows == self._capacity:
            self._capacity *= 2
            for k, a in self._arrays.items():
                grown = np.empty((self._capacity, *a.shape[1:]))
                grown[: self.rows] = a[: self.rows]
                self._arrays[k] = grown
        for k, v in row.items():
            try:
                self._arrays[k][self.rows] = v
            except KeyError:
                raise LogError(f"log row has a new signal {k!r} not in the first row") from None
            except ValueError:
                raise LogError(
                    f"signal {k!r} changed shape to {np.shape(v)} during the run "
                    f"(first row: {self._arrays[k].shape[1:]})"
                ) from None
        if len(row) != len(self._arrays):
            missing = sorted(set(self._arrays) - set(row))
            raise LogError(f"log row lacks signals {missing} present in the first row")
        self.rows += 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded rows (copies trimmed to the row count)."""
        return {k: a[: self.rows].copy() for k, a in self._arrays.items()}

    def build(self, meta: dict, rows: int | None = None) -> Log:
        """A :class:`Log` from the recorded rows (the first ``rows`` only, if given)."""
        data = self.arrays()
        if rows is not None:
            data = {k: v[:rows] for k, v in data.items()}
        missing = [n for n in REQUIRED if n not in data]
        if missing:
            raise LogError(f"the recorded rows lack the required signals {missing}")
        required = {n: data.pop(n) for n in REQUIRED}
        return Log(**required, extra=data, meta=meta)
