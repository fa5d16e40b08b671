"""Library messages on stderr that never break a progress bar.

The command line shows the library's ``logging`` records (the initial state projected, a
sweep's notes) on stderr, where the progress bars of runs and sweeps are drawn too. A plain
stream handler would write a note into the middle of a bar's line. :class:`BarSafeHandler`
writes through ``tqdm.write`` while a bar is open (tqdm clears the bar, writes the line and
draws the bar again below it), and as a plain stream handler otherwise. tqdm is not imported
here: a bar exists only once something imported it.
"""

from __future__ import annotations

import logging
import sys


class BarSafeHandler(logging.StreamHandler):
    """A stream handler whose lines go above any open tqdm bar instead of into it."""

    def emit(self, record: logging.LogRecord) -> None:
        tqdm_module = sys.modules.get("tqdm")
        bars = getattr(getattr(tqdm_module, "tqdm", None), "_instances", None)
        if not bars:
            super().emit(record)
            return
        try:
            tqdm_module.tqdm.write(self.format(record), file=self.stream)
        except Exception:  # as logging.StreamHandler does: never raise from a message
            self.handleError(record)
