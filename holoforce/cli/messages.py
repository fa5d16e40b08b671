"""Library messages on stderr that never break a progress bar.

The command line shows the library's ``logging`` records (the initial state projected, a
sweep's notes) on stderr, where the progress bars of runs and sweeps are drawn too. A plain
stream handler would write a note into the middle of a bar's line. :class:`BarSafeHandler`
writes through ``tqdm.write`` while a bar is open (tqdm clears the bar, writes the line and
draws the bar again below it), and as a plain stream handler otherwise. tqdm is not imported
here: a bar exists only once something imported it.

A sweep's worker processes inherit the handler, and with it a copy of the parent's bar that
they must not draw (it would print a stale bar). A worker's line therefore starts with a
carriage return (and, in a terminal, an erase-line), so that it replaces the parent's bar line
instead of continuing it; the parent draws its bar again on the next update.
"""

from __future__ import annotations

import logging
import os
import sys

#: Erase the current terminal line (ANSI), before a worker's note in a terminal.
ERASE_LINE = "\x1b[2K"


class BarSafeHandler(logging.StreamHandler):
    """A stream handler whose lines go above any open tqdm bar instead of into it."""

    def __init__(self, stream=None) -> None:
        super().__init__(stream)
        self.pid = os.getpid()

    def emit(self, record: logging.LogRecord) -> None:
        if os.getpid() != self.pid:  # a worker: start a line of its own, draw no bar
            try:
                tty = bool(getattr(self.stream, "isatty", lambda: False)())
                self.stream.write("\r" + (ERASE_LINE if tty else "") + self.format(record) + "\n")
                self.flush()
            except Exception:
                self.handleError(record)
            return
        tqdm_module = sys.modules.get("tqdm")
        bars = getattr(getattr(tqdm_module, "tqdm", None), "_instances", None)
        if not bars:
            super().emit(record)
            return
        try:
            tqdm_module.tqdm.write(self.format(record), file=self.stream)
        except Exception:  # as logging.StreamHandler does: never raise from a message
            self.handleError(record)
