"""``holoforce.run(scenario, out=...)``: a scenario run and every file ``holoforce run`` writes.

One call builds the simulation, integrates it, and writes into ``out`` the outputs asked for
(``outputs``, :data:`~holoforce.outputs.settings.OUTPUTS`; all of them by default):

* ``log``, ``summary``: ``log.npz`` and ``summary.json`` (each atomically; also for a diverged
  run, up to the divergence, before the :class:`~holoforce.exceptions.DivergenceError`
  propagates),
* ``plots``: the run's plots (:data:`~holoforce.outputs.plots.RUN_PLOTS`; the paper's
  Figs. 2–6 for the paper's example or with ``paper_figures=True``),
* ``view``: ``view.html``, the 3-D animation,
* ``report``: ``report.md`` (:func:`holoforce.outputs.hooks.write_report`).

The plots and the view are drawn on a pool of processes while this process writes the report
(:mod:`holoforce.outputs.render`; ``workers=1`` draws them here, in turn); the pool is started
before the simulation, so that its workers prepare on the other cores as this one simulates.

The command line (``holoforce run``) is this function with its flags: there is no second
implementation. The folder is checked before any work: ``out`` defaults to
:func:`default_out` (``runs/<name>``, and the overrides, so that runs with other settings do
not collide), and a non-empty folder is refused unless ``force``, which removes the files the
folder's previous run wrote (:mod:`holoforce.outputs.manifest`: no older plot stays beside the
new ones) once the new run is simulated, and nothing else.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import check_free_space, check_names, check_writable
from ..exceptions import (
    DivergenceError,
    HoloforceError,
    OutputExistsError,
    OutputOptionError,
    OutputPathError,
    OutputWriteError,
    RunInterrupted,
    format_choices,
)
from ..scenario import Scenario, load_scenario
from ..simulation.log import Log
from ..simulation.progress import Progress
from ..simulation.simulate import Simulation, build_simulation
from .hooks import check_report_options, write_report, write_run_outputs
from .manifest import check_manifest, remove_previous, write_manifest
from .render import output_pool, output_tasks
from .settings import DEFAULT_OUTPUTS, OUTPUTS
from .summary import summarize, write_summary

LOGGER = logging.getLogger(__name__)

#: The files of every run, in its folder.
LOG_FILE = "log.npz"
SUMMARY_FILE = "summary.json"

#: Where runs go by default (relative to the working folder).
RUNS_DIR = Path("runs")

#: A default folder name longer than this gets a hash of the overrides instead of them.
MAX_NAME = 80


@dataclass
class RunResult:
    """What :func:`run` did: the folder, the log and summary, and every file written."""

    out: Path
    log: Log
    summary: dict[str, Any]
    files: list[Path] = field(default_factory=list)
    simulation: Simulation | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        return f"RunResult(out={str(self.out)!r}, files={[p.name for p in self.files]})"


def default_out(scenario: Scenario, root: str | Path = RUNS_DIR) -> Path:
    """``runs/<name>``, with ``+key=value`` for each override (``runs/paper_two_link+``
    ``controller.kind=no_robust``); a hash of the overrides when that is longer than
    :data:`MAX_NAME`."""
    base = scenario.folder_name  # one safe path component (a name that is a path is refused)
    if len(base) > MAX_NAME:  # a 300-character name: too long for a file name
        base = f"{base[: MAX_NAME - 11]}-{hashlib.sha1(base.encode()).hexdigest()[:10]}"
    name = base
    overrides = scenario.overrides or {}
    if overrides:
        parts = [f"{key}={_slug(json.dumps(value) if not isinstance(value, str) else value)}"
                 for key, value in sorted(overrides.items())]  # fmt: skip
        name = "+".join([name, *parts])
        if len(name) > MAX_NAME:
            digest = hashlib.sha1(
                json.dumps(overrides, sort_keys=True, default=str).encode()
            ).hexdigest()[:10]
            name = f"{base[: MAX_NAME - 11]}+{digest}"
    return Path(root) / name


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "_"


def check_out(out: str | Path, force: bool = False) -> Path:
    """The run's folder, refused when it is a file, or a non-empty folder without ``force``.

    Raises:
        OutputExistsError: names the folder and the way out (``force``, another folder).
    """
    out = check_names(Path(out), what="output folder")  # before any stat of a too-long name
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"output path {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise OutputExistsError(
            f"output folder {out} exists and is not empty; use --force (force=True) to write "
            "into it or --out (out=...) to choose another"
        )
    check_manifest(out)  # a FIFO, folder or link as manifest: refused now, not after the run
    return check_writable(out, folder=True)


def resolve_outputs(
    outputs: bool | str | Iterable[str] = True,
    *,
    plots: bool = True,
    html: bool = True,
    report: bool = True,
) -> frozenset[str]:
    """The outputs a run writes: ``outputs`` (names of :data:`OUTPUTS`, as a list or one
    comma-separated string; ``True`` all of :data:`DEFAULT_OUTPUTS`, ``False`` the log and
    summary only) without the plots, view or report that ``plots``, ``html``, ``report`` turn
    off.

    Raises:
        OutputOptionError: an unknown name, or none at all (the message lists the valid ones).
    """
    if outputs is True or outputs is False:
        names = list(DEFAULT_OUTPUTS if outputs else ("log", "summary"))
    else:
        items = outputs.split(",") if isinstance(outputs, str) else list(outputs)
        names = [str(name).strip() for name in items if str(name).strip()]
    unknown = [name for name in names if name not in OUTPUTS]
    if unknown or not names:
        what = f"unknown output {unknown[0]!r}" if unknown else "no output asked for"
        raise OutputOptionError(f"{what}; expected some of {format_choices(OUTPUTS)}")
    off = {"plots": not plots, "view": not html, "report": not report}
    return frozenset(name for name in names if not off.get(name, False))


def write_log_and_summary(
    log: Log, out: Path, outputs: Iterable[str] = ("log", "summary")
) -> tuple[list[Path], dict[str, Any]]:
    """Write ``log.npz`` and ``summary.json`` (atomically) where ``outputs`` names them;
    return the written paths and the summary (computed either way)."""
    out.mkdir(parents=True, exist_ok=True)
    outputs = set(outputs)
    paths = [log.save(out / LOG_FILE)] if "log" in outputs else []
    summary = summarize(log)
    if "summary" in outputs:
        paths.append(write_summary(summary, out / SUMMARY_FILE))
    return paths, summary


def keep_log(
    log: Log, folder: Path, outputs: Iterable[str] = ("log", "summary")
) -> tuple[list[Path], dict[str, Any]]:
    """:func:`write_log_and_summary` (of ``outputs``) into ``folder`` after the older run's
    files are removed (``force``); when that fails (a full disk, a folder removed during the
    run), the log is written to a new private folder that works (:func:`rescue_folder`) and
    the error says where: a simulated run is never lost to an output failure.

    Raises:
        OutputPathError: the folder cannot take the log (the message names where it is).
    """
    try:
        remove_previous(folder)  # a forced run: the older run's files (outputs.manifest)
        return write_log_and_summary(log, folder, outputs)
    except (HoloforceError, OSError) as exc:
        for place in rescue_folders():
            try:
                kept = log.save(place / LOG_FILE)
            except (HoloforceError, OSError):
                continue
            raise OutputPathError(
                f"{exc}; the run's log is kept at {kept} (view or plot it from there)"
            ) from exc
        raise


def rescue_folders():
    """Folders to keep a log in when its run folder fails, in order: a new private folder in
    the per-user cache, then in the temporary folder."""
    import tempfile

    from ..cache import cache_dir

    for parent in (lambda: cache_dir() / "rescued", lambda: Path(tempfile.gettempdir())):
        try:
            root = parent()
            root.mkdir(mode=0o700, parents=True, exist_ok=True)
            yield Path(tempfile.mkdtemp(prefix="holoforce-log-", dir=root))
        except (HoloforceError, OSError):
            continue


@contextlib.contextmanager
def _after_the_log(log_path: Path):
    """An output after the log (plots, view, report, manifest) that fails is an error that
    says the log is kept, and how to redraw the rest."""
    try:
        yield
    except (HoloforceError, KeyboardInterrupt):
        raise
    except Exception as exc:  # a mesh that is no mesh, a renderer's error, ...
        raise OutputWriteError(
            f"the run finished and its log is written ({log_path}), but writing its outputs "
            f"failed: {type(exc).__name__}: {exc}; redraw them with holoforce plot / "
            f"holoforce view {log_path}"
        ) from exc


def _log_bytes(sim: Simulation) -> int:
    """The estimated size of the run's log file (its budget's log, :mod:`..simulation.budget`)."""
    from ..simulation.simulate import budget

    nominal = sim.constraint.nominal
    return budget(sim.scenario, sim.robot.nv, nominal.m, sim.parameterization).log_bytes


def run(
    scenario: Scenario | str | Path | None = None,
    out: str | Path | None = None,
    *,
    overrides: Mapping[str, Any] | None = None,
    force: bool = False,
    progress: Progress | bool = False,
    outputs: bool | str | Iterable[str] = True,
    plots: bool = True,
    paper_figures: bool = False,
    html: bool = True,
    report: bool = True,
    baselines: bool = False,
    fps: float | None = None,
    speed: float | None = None,
    format: str = "png",
    dpi: float | None = None,
    on_baseline: Callable[[str], None] | None = None,
    workers: int | None = None,
) -> RunResult:
    """Run a scenario and write what ``holoforce run`` writes; return a :class:`RunResult`.

    Args:
        scenario: a :class:`Scenario`, a TOML file, a name of ``examples/`` (default: the
            paper's example).
        out: the folder (default :func:`default_out`).
        overrides: dotted-key overrides (``{"simulation.duration": 2.0}``).
        force: write into a non-empty folder: the files of the run that wrote it before are
            removed (its manifest, :mod:`holoforce.outputs.manifest`), nothing else.
        progress: ``True`` shows a progress bar; or a callable ``progress(t, t_end)``.
        outputs: what to write, names of :data:`~holoforce.outputs.settings.OUTPUTS` (a list
            or ``"log,summary,plots"``); ``True`` (default) everything, ``False`` only
            ``log.npz`` and ``summary.json`` (:func:`resolve_outputs`).
        plots, html, report: ``False`` leaves out the plots, the view, the report.
        paper_figures, fps, speed: as :func:`~holoforce.outputs.hooks.write_run_outputs`;
            ``format`` (png, svg, pdf) and ``dpi`` of the figures.
        baselines: compare the baseline controllers in the report (three more runs;
            ``on_baseline(kind)`` is called before each).
        workers: processes that draw the plots and the view while the report is written
            (default: one per core; 1 draws them in this process, in turn).

    Raises:
        ScenarioError: the scenario or an override is invalid.
        OutputOptionError: ``outputs`` names an unknown output (checked first).
        OutputExistsError: ``out`` is not empty and ``force`` is false (checked first).
        OutputPathError: ``out`` cannot be written (checked first).
        DivergenceError: the run diverged, or user code raised (its log up to then is
            written first); RunInterrupted (Ctrl-C) likewise.
    """
    if isinstance(scenario, Scenario):
        scn = scenario.with_overrides(overrides)
    else:
        scn = load_scenario(scenario, overrides=overrides)
    from .plots import check_format

    check_format(format)
    chosen = resolve_outputs(outputs, plots=plots, html=html, report=report)
    if "report" in chosen:
        check_report_options(scn, baselines=baselines)
    # absolute before any user code runs: a factory's os.chdir cannot move the outputs
    folder = check_out(out if out is not None else default_out(scn), force).absolute()
    drawn = output_tasks(plots="plots" in chosen, paper_figures=paper_figures,
                         view="view" in chosen)  # fmt: skip
    with output_pool(len(drawn), workers) as pool:  # started now: it imports as this simulates
        sim = build_simulation(scn)
        check_free_space(folder, _log_bytes(sim))  # a full disk: refused now, not after the run
        try:
            log = sim.run(progress=progress)
        except (DivergenceError, RunInterrupted) as exc:  # keep what was simulated
            if exc.log is not None:
                paths = keep_log(exc.log, folder, chosen)[0]
                write_manifest(folder, paths)
                LOGGER.warning("partial log written: %s", ", ".join(map(str, paths)) or "nothing")
            raise
        files, summary = keep_log(log, folder, chosen)
        log_path = folder / LOG_FILE

        def write_the_report() -> list[Path]:
            return write_report(log, folder, baselines=baselines, on_baseline=on_baseline,
                                simulation=sim)  # its plant: the report builds no second one

        alongside = write_the_report if "report" in chosen else None
        with _after_the_log(log_path):
            if drawn:
                files += write_run_outputs(
                    log, folder, plots="plots" in chosen, paper_figures=paper_figures,
                    html="view" in chosen, fps=fps, speed=speed, format=format, dpi=dpi,
                    workers=workers, alongside=alongside, pool=pool,
                )  # fmt: skip
            elif alongside is not None:
                files += alongside()
            files.append(write_manifest(folder, files))
    return RunResult(folder, log, summary, files, sim)
