"""``holoforce.run(scenario, out=...)``: a scenario run and every file ``holoforce run`` writes.

One call builds the simulation, integrates it, and writes into ``out``:

* ``log.npz`` and ``summary.json`` (each atomically; also for a diverged run, up to the
  divergence, before the :class:`~holoforce.exceptions.DivergenceError` propagates),
* the plots (:func:`holoforce.outputs.plots.plot_run`; the paper's Figs. 2–6 for the paper's
  example or with ``paper_figures=True``) and ``view.html``
  (:func:`holoforce.outputs.hooks.write_run_outputs`),
* ``report.md`` for the paper's example (:func:`holoforce.outputs.hooks.write_report`).

The command line (``holoforce run``) is this function with its flags: there is no second
implementation. The folder is checked before any work: ``out`` defaults to
:func:`default_out` (``runs/<name>``, and the overrides, so that runs with other settings do
not collide), and a non-empty folder is refused unless ``force``, which removes the files the
folder's previous run wrote (:mod:`holoforce.outputs.manifest`: no older plot stays beside the
new ones) once the new run is simulated, and nothing else.
"""

from __future__ import annotations

import hashlib
import json
import logging
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import check_writable
from ..exceptions import DivergenceError, OutputExistsError, RunInterrupted
from ..scenario import Scenario, load_scenario
from ..simulation.log import Log
from ..simulation.progress import Progress
from ..simulation.simulate import Simulation, build_simulation
from .hooks import check_report_options, write_report, write_run_outputs
from .manifest import remove_previous, write_manifest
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
    name = scenario.folder_name  # one safe path component (a name that is a path is refused)
    overrides = scenario.overrides or {}
    if overrides:
        parts = [f"{key}={_slug(json.dumps(value) if not isinstance(value, str) else value)}"
                 for key, value in sorted(overrides.items())]  # fmt: skip
        name = "+".join([name, *parts])
        if len(name) > MAX_NAME:
            digest = hashlib.sha1(
                json.dumps(overrides, sort_keys=True, default=str).encode()
            ).hexdigest()[:10]
            name = f"{scenario.folder_name}+{digest}"
    return Path(root) / name


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "_"


def check_out(out: str | Path, force: bool = False) -> Path:
    """The run's folder, refused when it is a file, or a non-empty folder without ``force``.

    Raises:
        OutputExistsError: names the folder and the way out (``force``, another folder).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"output path {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise OutputExistsError(
            f"output folder {out} exists and is not empty; use --force (force=True) to write "
            "into it or --out (out=...) to choose another"
        )
    return check_writable(out, folder=True)


def write_log_and_summary(log: Log, out: Path) -> tuple[Path, Path, dict[str, Any]]:
    """Write ``log.npz`` and ``summary.json`` (atomically); return their paths and the summary."""
    out.mkdir(parents=True, exist_ok=True)
    log_path = log.save(out / LOG_FILE)
    summary = summarize(log)
    return log_path, write_summary(summary, out / SUMMARY_FILE), summary


def run(
    scenario: Scenario | str | Path | None = None,
    out: str | Path | None = None,
    *,
    overrides: Mapping[str, Any] | None = None,
    force: bool = False,
    progress: Progress | bool = False,
    outputs: bool = True,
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
        outputs: ``False`` writes only ``log.npz`` and ``summary.json``.
        plots, paper_figures, html, fps, speed: as
            :func:`~holoforce.outputs.hooks.write_run_outputs`; ``format`` (png, svg, pdf)
            and ``dpi`` of the figures.
        report, baselines: ``report.md`` of the paper's example, with the baseline
            controllers compared (three more runs; ``on_baseline(kind)`` is called before each).

    Raises:
        ScenarioError: the scenario or an override is invalid.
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
    if outputs and report:
        check_report_options(scn, baselines=baselines)
    # absolute before any user code runs: a factory's os.chdir cannot move the outputs
    folder = check_out(out if out is not None else default_out(scn), force).absolute()
    sim = build_simulation(scn)
    try:
        log = sim.run(progress=progress)
    except (DivergenceError, RunInterrupted) as exc:  # keep what was simulated
        if exc.log is not None:
            remove_previous(folder)
            paths = write_log_and_summary(exc.log, folder)[:2]
            write_manifest(folder, paths)
            LOGGER.warning("partial log written: %s", ", ".join(map(str, paths)))
        raise
    remove_previous(folder)  # a forced run: the older run's files (outputs.manifest)
    log_path, summary_path, summary = write_log_and_summary(log, folder)
    files = [log_path, summary_path]
    if outputs:
        files += write_run_outputs(
            log, folder, plots=plots, paper_figures=paper_figures, html=html, fps=fps,
            speed=speed, format=format, dpi=dpi,
        )  # fmt: skip
        if report:
            files += write_report(log, folder, baselines=baselines, on_baseline=on_baseline)
    files.append(write_manifest(folder, files))
    return RunResult(folder, log, summary, files, sim)
