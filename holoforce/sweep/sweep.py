"""Running a sweep: validate, skip what is done, run the rest on an engine, write as it comes.

:func:`run_sweep` is the generic driver (any :class:`~holoforce.sweep.runner.CaseRunner`);
:func:`sweep_scenario` is what ``holoforce sweep`` calls: a scenario file, its
``[sweep.aliases]``, ``--vary`` texts, and a full simulation per case.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from tqdm.auto import tqdm

from ..exceptions import HoloforceError, ResourceLimitError, ScenarioError, format_choices
from ..scenario import load_scenario, scenario_path
from ..scenario.scenario import SweepDefaults
from ..simulation.budget import format_duration
from .engines import Engine, LocalEngine, _check_workers, default_workers
from .metrics import l2_margin
from .notes import aggregate_notes, recording_notes
from .report import write_report
from .results import ResultStore, SweepMismatchError
from .runner import DIVERGED, FAILED, OK, CaseRunner, SimulationRunner
from .spec import DEFAULT_SEED_KEY, Case, PointSpec, SweepSpec, check_aliases, parse_axis

LOGGER = logging.getLogger(__name__)


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep did: its folder, all its rows (sorted), and how many cases ran now."""

    directory: Path
    rows: list[dict]
    ran: int
    skipped: int

    def count(self, status: str) -> int:
        return sum(1 for r in self.rows if r.get("status") == status)

    @property
    def summary(self) -> str:
        return (
            f"{len(self.rows)} runs ({self.ran} now, {self.skipped} resumed): "
            f"{self.count(OK)} finished, {self.count(DIVERGED)} diverged, "
            f"{self.count(FAILED)} failed"
        )


def run_sweep(
    runner: CaseRunner,
    spec: SweepSpec,
    out: str | Path,
    *,
    engine: Engine | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    description: Mapping | None = None,
    report: bool = True,
    scenario: str | Path = "SCENARIO",
    rank_by: str | None = None,
    worst: int = 5,
    interval: float = 1.0,
    limits: SweepDefaults | None = None,
    allow_large: bool = False,
) -> SweepOutcome:
    """Run every case of ``spec`` not yet in ``out`` and write the table and the report.

    The cases are made one at a time as the engine asks for them. A sweep larger than
    ``limits`` (``max_cases``, ``max_hours``; default :class:`SweepDefaults`) is refused before
    anything runs unless ``allow_large``. The cases are validated (``runner.validate``) before
    anything is written, so an unknown key stops the sweep before any run. Finished cases
    are journaled one by one; with ``resume`` the cases already in ``out`` are not run again.
    """
    check_rank_by(rank_by, runner.metric_names())
    cases = spec.cases()
    engine = engine if engine is not None else LocalEngine()
    check_size(
        len(cases), runner.estimate(cases[0]), engine.workers,
        limits=limits or SweepDefaults(), allow_large=allow_large,
    )  # fmt: skip
    with recording_notes():  # validation builds the first case: its notes are said with theirs
        runner.validate(cases)
    description = {"spec": spec.to_dict(), "cases": len(cases), **(description or {})}
    with ResultStore.open(
        out, description, spec.keys, resume=resume, force=force, interval=interval
    ) as store:
        _check_resumed(store, cases)
        done = store.done
        skipped = len(done)
        todo = (case for case in cases if case.index not in done)
        ran, notes = 0, []
        if skipped < len(cases):
            bar = tqdm(
                total=len(cases),
                initial=skipped,
                disable=not progress,
                unit="run",
                desc="sweep",
                dynamic_ncols=True,
            )
            with bar, engine:
                bar.set_postfix_str(engine.describe(), refresh=False)
                for case, result in engine.imap_unordered(runner, todo):
                    store.add(case, result)
                    notes.extend(result.notes)
                    ran += 1
                    bar.update(1)
        rows = store.rows()
    for line in aggregate_notes(notes):  # once per sweep, not once per case
        LOGGER.info("%s", line)
    directory = Path(out)
    if report:
        numeric = [axis.key for axis in spec.axes if axis.numeric]
        write_report(
            directory,
            rows,
            cases,
            scenario=scenario,
            params=spec.keys,
            numeric_params=numeric,
            rank_by=rank_by,
            worst=worst,
        )
    return SweepOutcome(directory, rows, ran=ran, skipped=skipped)


def check_rank_by(rank_by: str | None, names: frozenset[str] | None) -> None:
    """Refuse, before any run, a ``rank_by`` that no case's metrics can have.

    ``names`` are the runner's metric names (:meth:`CaseRunner.metric_names`; ``None``: not
    known, then the report warns after the runs). A name ``v.0`` (a vector's entry) or ``t.k``
    (a table's) is accepted when ``v`` or ``t`` is a metric.
    """
    if rank_by is None or names is None:
        return
    if rank_by in names or rank_by.split(".", 1)[0] in names:
        return
    raise ScenarioError(
        f"--rank-by (rank_by) {rank_by!r} is not a metric of the cases; they have "
        f"{format_choices(names, limit=100)} (vectors as NAME.0, NAME.1, ...)"
    )


def check_size(
    cases: int,
    seconds_per_case: float | None,
    workers: int,
    *,
    limits: SweepDefaults,
    allow_large: bool = False,
) -> None:
    """Refuse a sweep of more than ``limits.max_cases`` cases or ``limits.max_hours`` hours.

    The time is estimated from one case (``seconds_per_case``, ``None``: unknown) over the
    engine's workers. ``allow_large`` confirms a larger sweep.

    Raises:
        ResourceLimitError: the sweep is too large, with its size, its time and the limits.
    """
    if allow_large:
        return
    hours = None if seconds_per_case is None else cases * seconds_per_case / max(workers, 1) / 3600
    found = []
    if cases > limits.max_cases:
        found.append(f"{cases:,} cases (sweep.max_cases = {limits.max_cases:,})")
    if hours is not None and hours > limits.max_hours:
        found.append(
            f"about {format_duration(hours * 3600)} on {workers} worker(s) "
            f"(sweep.max_hours = {limits.max_hours:g})"
        )
    if not found:
        return
    time = "" if hours is None else f"; estimated time {format_duration(hours * 3600)}"
    raise ResourceLimitError(
        "the sweep is too large to start: " + " and ".join(found) + f"{time}. Narrow the "
        "--vary ranges or --samples, raise the limits (--set sweep.max_cases=N, "
        "--set sweep.max_hours=H), or confirm with --allow-large"
    )


def check_workers(
    workers: int | None, cases: int, *, limits: SweepDefaults, cores: int | None = None
) -> tuple[int, str]:
    """The local workers of a sweep, and a note when fewer than asked: at most the cores of
    this machine (``sweep.max_workers``, 0 = the cores) and at most the cases.

    Returns ``(workers, note)`` (``note`` empty when ``workers`` is what was asked).
    """
    asked = _check_workers(workers)
    cores = default_workers() if cores is None else cores
    cap = limits.max_workers or cores
    chosen = max(1, min(asked, cap, cases))
    if workers is None or chosen == asked:
        return chosen, ""
    if chosen == cases and cases < min(asked, cap):
        return chosen, f"--workers {asked}: {chosen} worker(s), one per case"
    where = (
        f"the {cores} cores of this machine (sweep.max_workers = 0)" if not limits.max_workers
        else f"sweep.max_workers = {limits.max_workers}"
    )  # fmt: skip
    return chosen, (
        f"--workers {asked} capped at {chosen}, {where}: more processes than cores only slow "
        "the sweep down; --set sweep.max_workers=N allows N"
    )


def all_failed(outcome: SweepOutcome) -> bool:
    """True when the sweep has cases and none of them finished (every one diverged or failed):
    ``holoforce sweep`` then exits with status 1."""
    return bool(outcome.rows) and outcome.count(OK) == 0


def _check_resumed(store: ResultStore, cases: Sequence[Case]) -> None:
    for row in store.rows():
        index = row["case"]
        case = cases[index] if 0 <= index < len(cases) else None
        same = case is not None and all(row.get(k) == v for k, v in case.params.items())
        if not same or row.get("seed") != case.seed:
            raise SweepMismatchError(
                f"{store.directory}: finished case {row['case']} does not match this sweep's "
                "case of that index; resume with the same arguments, or --force"
            )


# --- scenarios ----------------------------------------------------------------------------


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes (``"missing"`` if it cannot be read)."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
    except OSError:
        return "missing"
    return digest.hexdigest()


def input_files(scn) -> list[Path]:
    """The files a scenario names besides itself, resolved: its robot's URDF, its constraint's
    TOML and a python kind's factory file (the fingerprint of a sweep covers them, so that
    ``--resume`` after an edit of one is refused naming it). A factory given as a module
    (``package.module:FUNCTION``) is not a file of the scenario's and is not covered."""
    from ..constraints.loader import _read_toml, constraint_path
    from ..robot.examples import find_example
    from ..robot.robot import PROJECT_URDF_DIR

    base = Path(scn.base_dir) if scn.base_dir else Path.cwd()
    files: list[Path] = []
    model = Path(scn.robot.model)
    candidates = [model, base / model, PROJECT_URDF_DIR / f"{scn.robot.model}.urdf"]
    urdf = next((p for p in candidates if p.suffix == ".urdf" and p.is_file()), None)
    if urdf is None:
        with contextlib.suppress(HoloforceError):
            urdf = find_example(scn.robot.model).urdf
    if urdf is not None:
        files.append(Path(urdf))
    spec = scn.constraint
    definition, folder = spec.definition, base
    if definition is None and spec.name is not None:
        with contextlib.suppress(HoloforceError, OSError):
            toml = constraint_path(spec.name, base)
            files.append(toml)
            definition = _read_toml(toml, spec.dotted_overrides())
            folder = toml.parent
    factory = (definition or {}).get("factory")
    if isinstance(factory, str) and factory.rpartition(":")[0].endswith(".py"):
        target = Path(factory.rpartition(":")[0]).expanduser()
        files.append(target if target.is_absolute() else folder / target)
    return [p.resolve() for p in files]


def scenario_aliases(scenario: str | Path) -> dict[str, str]:
    """The ``[sweep.aliases]`` table of a scenario file ({} if it has none)."""
    return check_aliases(load_scenario(scenario).sweep.aliases)


def build_spec(
    scenario: str | Path,
    vary: Sequence[str],
    *,
    aliases: Mapping[str, str] | None = None,
    **options,
) -> SweepSpec:
    """A :class:`SweepSpec` from ``--vary`` texts, with the scenario's aliases (and more).

    The other keywords (``samples``, ``seed``, ``fixed``, ``seed_key``, ``common_seed``) are
    :class:`SweepSpec`'s.
    """
    table = {**scenario_aliases(scenario), **(aliases or {})}
    return SweepSpec([parse_axis(text) for text in vary], aliases=table, **options)


#: The scenario tables ``--set-from`` reads a sweep from.
SET_TABLES = ("uncertainty_set",)


def spec_from_set(
    scenario: str | Path,
    table: str = "uncertainty_set",
    *,
    size: int | None = None,
    seed: int | None = None,
    fixed: Mapping[str, object] | None = None,
    seed_key: str | None = DEFAULT_SEED_KEY,
    common_seed: bool = False,
) -> PointSpec:
    """The cases of the scenario's ``[uncertainty_set]`` (its rule; ``size``, ``seed`` override
    the set's): ``holoforce sweep --set-from uncertainty_set``. The set's seed is also the
    sweep seed (each case's simulation seed derives from it)."""
    if table not in SET_TABLES:
        raise ScenarioError(
            f"--set-from {table!r}: unknown table; valid: {format_choices(SET_TABLES)}"
        )
    loaded = load_scenario(scenario, overrides=dict(fixed or {}))
    uset = loaded.uncertainty_set.resolve(loaded)
    seed = uset.seed if seed is None else int(seed)
    points = uset.points(size, seed)
    rule = {**uset.describe(), "size": len(points), "seed": seed}
    return PointSpec(
        uset.keys, points, rule=rule, seed=seed, fixed=fixed, seed_key=seed_key,
        common_seed=common_seed,
    )  # fmt: skip


def sweep_scenario(
    scenario: str | Path, spec: SweepSpec, out: str | Path, **options
) -> SweepOutcome:
    """A sweep of full simulations of one scenario file (what ``holoforce sweep`` runs).

    The keywords (``engine``, ``resume``, ``force``, ``progress``, ``rank_by``, ``worst``,
    ``report``, ``allow_large``) are :func:`run_sweep`'s; its description, limits and rerun
    commands come from the scenario. The transient of the after-transient metrics is the
    scenario's ``simulation.transient`` (vary or fix it like any key), so that each worst
    case's rerun command reproduces its row.
    """
    path = scenario_path(scenario)
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc}") from exc
    runner = SimulationRunner(path, metrics=[l2_margin])
    first = load_scenario(path, overrides=dict(spec.case(0).overrides))
    description = {
        "scenario": str(path.resolve()),
        "scenario_sha256": hashlib.sha256(text).hexdigest(),
        "inputs_sha256": {str(p): file_sha256(p) for p in input_files(first)},
    }
    limits = first.sweep
    return run_sweep(
        runner, spec, out, description=description, scenario=scenario, limits=limits, **options
    )
