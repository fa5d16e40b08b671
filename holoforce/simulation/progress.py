"""A progress bar over simulated seconds: what ``simulate(..., progress=True)`` shows.

:class:`ProgressBar` is a ``progress(t, t_end)`` callable (the :data:`Progress` the
integrator calls about 200 times a run) that draws a tqdm bar on stderr, in a terminal and in
a notebook alike. :func:`progress_callback` turns the ``progress`` argument of
:func:`~holoforce.simulation.simulate` (``True``, ``False``/``None`` or a callable) into the
callable the integrator takes.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from ..exceptions import SimulationError

#: ``progress(t, t_end)``: called by the integrator as the simulated time t advances.
Progress = Callable[[float, float], None]


class ProgressBar:
    """A tqdm bar of the simulated time (s), created on the first call, closed at the end.

    Args:
        total: the simulated duration (s); ``None`` takes ``t_end`` of the first call.
        enabled: ``False`` draws nothing (so that callers need no branch).
    """

    def __init__(self, total: float | None = None, enabled: bool = True) -> None:
        self.total = total
        self.enabled = enabled
        self.bar = None
        self.done = 0.0
        self.finished = False  #: a bar was drawn to its end and closed

    def __call__(self, t: float, t_end: float) -> None:
        if not self.enabled:
            return
        if self.finished:
            if t >= self.done:  # the end reported again (the integrator's last call): no new bar
                return
            self.finished, self.done = False, 0.0  # a new run through the same callable
        if self.bar is None:
            from tqdm import tqdm

            total = round(self.total if self.total is not None else t_end, 6)
            self.bar = tqdm(
                total=total, unit="s", file=sys.stderr,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]",
            )  # fmt: skip
        if t > self.done:
            self.bar.update(t - self.done)
            self.done = t
        if t >= t_end:
            self.close()

    def close(self) -> None:
        """Close the bar (idempotent); later calls at or past its end draw nothing."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
            self.finished = True

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def progress_callback(progress: Progress | bool | None) -> Progress | None:
    """The integrator's callback for ``progress``: ``True`` a :class:`ProgressBar`,
    ``False``/``None`` none, a callable itself.

    Raises:
        SimulationError: ``progress`` is none of those.
    """
    if progress is None or progress is False:
        return None
    if progress is True:
        return ProgressBar()
    if callable(progress):
        return progress
    raise SimulationError(
        f"progress must be True, False, None or a callable progress(t, t_end), got {progress!r}"
    )
