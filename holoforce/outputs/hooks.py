"""What ``holoforce run`` writes beside a log: the run's plots and its 3-D animation.

:func:`write_run_outputs` is the hook the run command calls after a simulation:

* ``DIR/tracking.png``, ``force.png``, ``estimates.png``, ``torques.png``, ``residual.png``
  (:func:`holoforce.outputs.plots.plot_run`),
* ``DIR/fig2_position.png`` ... ``fig6_torques.png`` (the paper's Figs. 2–6) when asked
  (``paper_figures=True``) or when the run is the paper's example,
* ``DIR/view.html``, the self-contained meshcat animation (unless ``html=False``).

:func:`write_report` (called after those) writes ``DIR/report.md`` for every run: for the
paper's example the figures and metrics beside the paper's, the reconstruction choices, the
paper's claims and the L2 criterion; for any other run its metrics with units, its figures, the
law's guarantees checked on it and where its force error comes from
(:mod:`holoforce.outputs.report`). With ``baselines=True`` also the same scenario under the
baseline controllers (three or four more runs) and ``DIR/baselines.json``.

The options are plain keyword arguments: the command line (``holoforce run``) maps its flags
onto them.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

from ..simulation.records import RunRecords
from .plots import log_meta
from .render import VIEW_HTML, output_tasks, render_outputs

__all__ = ["VIEW_HTML", "check_report_options", "is_paper_run", "write_report", "write_run_outputs"]

#: Scenario names whose runs also get the paper's figures.
PAPER_SCENARIOS = ("paper_two_link",)


def is_paper_run(log) -> bool:
    """Whether a log is a run of the paper's example (its records' scenario name)."""
    return RunRecords.from_meta(log_meta(log)).name in PAPER_SCENARIOS


def write_run_outputs(
    log,
    out_dir: str | Path,
    *,
    plots: bool = True,
    paper_figures: bool = False,
    html: bool = True,
    fps: float | None = None,
    speed: float | None = None,
    format: str = "png",
    dpi: float | None = None,
    workers: int | None = None,
    alongside: Callable[[], list[Path]] | None = None,
    pool=None,
) -> list[Path]:
    """Write the plots (and the paper's figures, and ``view.html``) of a run into ``out_dir``,
    each file a task of :func:`holoforce.outputs.render.render_outputs`.

    Args:
        log: the run's :class:`~holoforce.simulation.log.Log`.
        out_dir: the run's folder (where ``log.npz`` is).
        plots: write the PNG plots.
        paper_figures: also draw the paper's Figs. 2–6 (always for the paper's example).
        html: write ``view.html``, the offline 3-D animation.
        fps, speed: its frame rate (default :data:`~holoforce.outputs.settings.DEFAULT_FPS`) and
            playback speed (default 1).
        format, dpi: the figures' file format (png, svg, pdf) and resolution.
        workers: processes drawing at once (default: one per core; 1 draws here, in turn).
        alongside: work done in this process while the pool draws (the run's report); the
            files it returns are listed last.
        pool: processes started before (:func:`holoforce.outputs.render.output_pool`).

    Returns:
        The written files: the plots, the paper's figures, ``view.html``, then
        ``alongside``'s.
    """
    tasks = output_tasks(
        plots=plots, paper_figures=plots and (paper_figures or is_paper_run(log)), view=html
    )
    return render_outputs(
        log, Path(out_dir), tasks, format=format, dpi=dpi, fps=fps, speed=speed,
        workers=workers, alongside=alongside, pool=pool,
    )  # fmt: skip


def check_report_options(scenario, *, baselines: bool = False) -> None:
    """Refuse, before any work, report options that a scenario's run would not honour.

    Every run writes ``report.md`` and the baselines run on every scenario, so nothing is
    refused today; the run calls this before any work so that a future option is checked there.
    """
    del scenario, baselines


def write_report(
    log,
    out_dir: str | Path,
    *,
    baselines: bool = False,
    on_baseline: Callable[[str], None] | None = None,
    simulation=None,
) -> list[Path]:
    """``report.md`` of a run: the paper's report for its example, the generic one otherwise.

    With ``baselines`` also run the baseline controllers and compare them
    (``on_baseline(kind)`` is called before each; default: a line on stderr). ``simulation``:
    the run's :class:`~holoforce.simulation.Simulation` (its true plant for the L2 criterion
    and the force analysis; default: rebuilt from the log's scenario).
    """
    from .claims import run_baselines
    from .report import write_paper_report, write_run_report

    rows = None
    if baselines:
        announce = on_baseline or (lambda kind: print(f"baseline {kind} ...", file=sys.stderr))
        rows = run_baselines(log, progress=announce)
    write = write_paper_report if is_paper_run(log) else write_run_report
    return write(log, Path(out_dir), baselines=rows, simulation=simulation)
