"""The files of a run drawn at once: each figure and the 3-D view a task of a process pool.

A run's plots, the paper's figures and ``view.html`` are independent files of the same log, and
drawing them is most of a short run's wall time (matplotlib lays out each figure's ticks and
text; the view poses the robot at every frame). :func:`render_outputs` gives each one a task
(:func:`output_tasks`: a figure name of :data:`~holoforce.outputs.plots.RUN_PLOTS` or
:data:`~holoforce.outputs.plots.PAPER_FIGURES`, or :data:`VIEW`) and runs them on a pool of
forked processes, one per core, while this process does the work it is given (``alongside``:
the report). Each file is written atomically by the function that writes it when drawn
serially (:func:`~holoforce.outputs.plots.save_figure`,
:func:`~holoforce.outputs.recording.write_html`), so the files are the same either way.

The pool forks: its workers start with the modules this process has imported and need no
import of their own. Where ``fork`` is not available, or with ``workers=1`` or one task, the
tasks run here, one after the other.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from collections.abc import Callable, Sequence
from pathlib import Path

from ..cores import available_cores
from .plots import PAPER_FIGURES, RUN_PLOTS, check_format, run_figures, save_figure

#: The task that writes the 3-D animation.
VIEW = "view"
#: Its file in the run's folder.
VIEW_HTML = "view.html"


def output_tasks(*, plots: bool, paper_figures: bool, view: bool) -> list[str]:
    """The tasks of a run's files, in the order their files are listed: the run's plots, the
    paper's figures (with ``plots`` and ``paper_figures``), the view."""
    tasks = list(RUN_PLOTS) if plots else []
    if plots and paper_figures:
        tasks += PAPER_FIGURES
    return tasks + ([VIEW] if view else [])


def render_one(
    log,
    out: Path,
    task: str,
    *,
    format: str = "png",
    dpi: float | None = None,
    fps: float | None = None,
    speed: float | None = None,
) -> Path:
    """Write the file of one task into ``out``: the figure ``task``, or ``view.html``."""
    if task == VIEW:
        from .recording import write_html
        from .settings import DEFAULT_FPS

        return write_html(log, out / VIEW_HTML, fps=fps or DEFAULT_FPS, speed=speed or 1.0)
    figure = run_figures(log, [task])[task]
    return save_figure(figure, out / f"{task}.{format}", dpi=dpi)


def render_outputs(
    log,
    out: str | Path,
    tasks: Sequence[str],
    *,
    format: str = "png",
    dpi: float | None = None,
    fps: float | None = None,
    speed: float | None = None,
    workers: int | None = None,
    alongside: Callable[[], list[Path]] | None = None,
) -> list[Path]:
    """Write the files of ``tasks`` (:func:`output_tasks`) into ``out``, ``workers`` at once
    (default: one per core, at most one per task), and call ``alongside()`` here meanwhile.

    Returns the written files in the order of ``tasks``, then those ``alongside`` returned.
    A task's exception is raised here (after ``alongside`` and the other tasks finished).
    """
    out = Path(out)
    check_format(format)
    options = {"format": format, "dpi": dpi, "fps": fps, "speed": speed}
    count = min(len(tasks), workers or available_cores())
    if count < 2 or "fork" not in multiprocessing.get_all_start_methods():
        files = [render_one(log, out, task, **options) for task in tasks]
        return files + (alongside() if alongside is not None else [])
    context = multiprocessing.get_context("fork")
    with cf.ProcessPoolExecutor(max_workers=count, mp_context=context) as pool:
        # the view first: the longest task, so that the figures fill the other workers
        order = sorted(range(len(tasks)), key=lambda k: tasks[k] != VIEW)
        futures = {k: pool.submit(render_one, log, out, tasks[k], **options) for k in order}
        extra = alongside() if alongside is not None else []  # forked already: no thread
        files = [futures[k].result() for k in range(len(tasks))]
    return files + extra
