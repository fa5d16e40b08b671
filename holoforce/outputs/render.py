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

The pool forks: its workers start with the modules this process has imported, matplotlib
included (imported once, here, for every worker). A run starts it before it simulates
(:func:`output_pool`), so that the workers load the figures' font (:func:`_prepare_worker`) on
the other cores while this one builds and integrates the run. The view's modules (meshcat,
with IPython and tornado: ≈ 0.3 s) are imported by the one worker that draws the view, in
that task, not by every worker. Where ``fork`` is not available, or with ``workers=1`` or
one task, the tasks run here, one after the other.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from .. import lifetime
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


def _pool_size(tasks: int, workers: int | None) -> int:
    """Processes for ``tasks`` files: ``workers`` (default one per core), at most one per
    task; 0 when they are drawn here (fewer than two, or no ``fork``)."""
    count = min(tasks, workers or available_cores())
    return count if count >= 2 and "fork" in multiprocessing.get_all_start_methods() else 0


def _prepare_worker() -> None:
    """A new worker's first work, while the run is simulated: it ends with the run's process
    (a killed run leaves no idle worker), Ctrl-C is the run's to handle (the pool is shut down
    with it), the figures' font loaded and mathtext's parser made (the residual's log ticks).
    The view's modules are left to the view's task: one worker needs them, not each."""
    import io

    lifetime.die_with_parent()  # first: the imports below take a while
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    from .settings import DEFAULT_DPI

    Figure, FigureCanvasAgg = _drawing_library()
    fig = Figure(figsize=(1, 1), dpi=DEFAULT_DPI)
    FigureCanvasAgg(fig)
    fig.text(0.5, 0.5, "θ̂ λ̃ 0.1")
    fig.text(0.5, 0.2, r"$\mathdefault{10^{-1}}$")  # a log axis's tick: mathtext's parser built
    fig.savefig(io.BytesIO(), format="png")  # the font files read, their glyph caches made


def _drawing_library():
    """matplotlib's ``Figure`` and Agg canvas (imported before the fork: once for every
    worker, not once in each)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    return Figure, FigureCanvasAgg


def _ready() -> None:
    """A task that only makes the pool start a worker (:func:`output_pool`)."""


@contextlib.contextmanager
def output_pool(tasks: int, workers: int | None = None) -> Iterator[cf.Executor | None]:
    """The processes that will draw ``tasks`` files (:func:`render_outputs` ``pool=``),
    started now (``None`` where they would be drawn here); shut down on leaving, the tasks
    not yet begun cancelled when leaving on an exception."""
    count = _pool_size(tasks, workers)
    if not count:
        yield None
        return
    _drawing_library()
    pool = cf.ProcessPoolExecutor(
        max_workers=count, mp_context=multiprocessing.get_context("fork"),
        initializer=_prepare_worker,
    )  # fmt: skip
    try:
        pool.submit(_ready)  # a forking pool forks all its workers at its first task
        yield pool
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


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
    pool: cf.Executor | None = None,
) -> list[Path]:
    """Write the files of ``tasks`` (:func:`output_tasks`) into ``out``, ``workers`` at once
    (default: one per core, at most one per task), and call ``alongside()`` here meanwhile.

    ``pool``: the processes of :func:`output_pool`, started before (``workers`` is then
    theirs); default: a pool made here for these tasks (or none, see :func:`_pool_size`).
    Returns the written files in the order of ``tasks``, then those ``alongside`` returned.
    A task's exception is raised here (after ``alongside`` and the other tasks finished).
    """
    out = Path(out)
    check_format(format)
    options = {"format": format, "dpi": dpi, "fps": fps, "speed": speed}
    if pool is None or len(tasks) < 2:
        if pool is None and _pool_size(len(tasks), workers):
            with output_pool(len(tasks), workers) as own:
                return render_outputs(log, out, tasks, **options, alongside=alongside, pool=own)
        files = [render_one(log, out, task, **options) for task in tasks]
        return files + (alongside() if alongside is not None else [])
    # the view first: the longest task, so that the figures fill the other workers
    order = sorted(range(len(tasks)), key=lambda k: tasks[k] != VIEW)
    futures = {k: pool.submit(render_one, log, out, tasks[k], **options) for k in order}
    extra = alongside() if alongside is not None else []  # forked already: no thread
    return [futures[k].result() for k in range(len(tasks))] + extra
