"""A sweep's notes: what the library says while the cases run, said once per sweep.

A case's build says things worth knowing once (the initial state projected onto the true
constraint, with its numbers): said by every case of a grid, they would repeat, from every
worker, with numbers that differ. While a case runs (:func:`recording_notes`), its thread's
info-level records of the ``holoforce`` loggers go with its result instead of to the terminal,
and :func:`aggregate_notes` makes one line of the notes that differ only in their numbers, each
number given as its range over the cases. Warnings still print as they come.
"""

from __future__ import annotations

import contextlib
import logging
import re
import threading
from collections.abc import Iterable, Iterator, Sequence

#: The loggers whose notes a case records (the library's), below this level (warnings print).
NOTES_LOGGER, NOTES_BELOW = "holoforce", logging.WARNING


class _CaseNotes(logging.Handler):
    """The library's notes of the cases running in this process, each case's apart.

    While a case runs, its thread's info-level records of the ``holoforce`` loggers are kept
    for its result and held back from every other handler of those loggers and the root's
    (through a filter on them: a logger's own filters never see its children's records); a
    record of another thread, or a warning, passes as before. The first case to start installs
    the handler and the filters, the last to finish removes them.
    """

    def __init__(self) -> None:
        super().__init__(logging.NOTSET)
        self.guard = threading.Lock()
        self.records: dict[int, list[str]] = {}  # per recording thread
        self.held: list[logging.Handler] = []
        self.hold = self._not_a_case_note  # the other handlers' filter while cases run

    def _note_of_a_case(self, record: logging.LogRecord) -> bool:
        return record.levelno < NOTES_BELOW and record.thread in self.records

    def _not_a_case_note(self, record: logging.LogRecord) -> bool:
        return not self._note_of_a_case(record)

    def emit(self, record: logging.LogRecord) -> None:
        if self._note_of_a_case(record):
            self.records[record.thread].append(record.getMessage())

    @contextlib.contextmanager
    def recording(self) -> Iterator[list[str]]:
        """The notes this thread's code logs inside the block."""
        ident = threading.get_ident()
        with self.guard:
            if not self.records:
                logger = logging.getLogger(NOTES_LOGGER)
                self.held = [*logger.handlers, *logging.getLogger().handlers]
                for handler in self.held:
                    handler.addFilter(self.hold)
                logger.addHandler(self)
            self.records[ident] = notes = []
        try:
            yield notes
        finally:
            with self.guard:
                del self.records[ident]
                if not self.records:
                    logging.getLogger(NOTES_LOGGER).removeHandler(self)
                    for handler in self.held:
                        handler.removeFilter(self.hold)
                    self.held = []


#: The one notes recorder of this process (the logging machinery it hooks is per process).
_NOTES = _CaseNotes()


def recording_notes() -> contextlib.AbstractContextManager[list[str]]:
    """Within: this thread's library notes are kept in the list it gives, not printed (what a
    case does; the sweep also holds the notes of its validation, which builds a case)."""
    return _NOTES.recording()


#: A number in a note (not a digit inside a name such as ``panda_link7``).
_NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![\w.])")


def aggregate_notes(notes: Iterable[str]) -> list[str]:
    """One line per kind of note: the notes that differ only in their numbers are one line,
    each number that varies given as its range ``lo…hi``, and how many cases said it.

    ``["q 0.5 -> 0.52 (|φ| 0.04)", "q 0.5 -> 0.53 (|φ| 0.05)"]`` gives
    ``["q 0.5 -> 0.52…0.53 (|φ| 0.04…0.05) (2 cases)"]``; the lines keep the order in which
    each kind was first said.
    """
    groups: dict[tuple[str, ...], list[list[str]]] = {}
    for note in notes:
        groups.setdefault(tuple(_NUMBER.split(note)), []).append(_NUMBER.findall(note))
    lines = []
    for text, numbers in groups.items():
        slots = [_span(column) for column in zip(*numbers, strict=True)]
        line = "".join(t + n for t, n in zip(text, [*slots, ""], strict=True))
        lines.append(line if len(numbers) == 1 else f"{line} ({len(numbers)} cases)")
    return lines


def _span(values: Sequence[str]) -> str:
    """The one value, or ``lo…hi`` of the values that differ (as they were written)."""
    if len(set(values)) == 1:
        return values[0]
    lo, hi = min(values, key=float), max(values, key=float)
    return f"{lo}…{hi}"
