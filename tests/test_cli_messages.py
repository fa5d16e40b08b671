"""Library notes on stderr go above an open progress bar, never into its line."""

from __future__ import annotations

import io
import logging

from tqdm import tqdm

from holoforce.cli import configure_logging
from holoforce.cli.messages import BarSafeHandler


def _lines(text: str) -> list[str]:
    return [part for line in text.split("\n") for part in line.split("\r") if part.strip()]


def test_a_note_during_a_bar_is_a_line_of_its_own():
    stream = io.StringIO()
    handler = BarSafeHandler(stream)
    handler.setFormatter(logging.Formatter("note: %(message)s"))
    logger = logging.getLogger("holoforce.test_messages")
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        with tqdm(total=10, file=stream, ascii=True) as bar:
            bar.update(3)
            logger.info("case 4 diverged")
            bar.update(7)
    finally:
        logger.removeHandler(handler)
    lines = _lines(stream.getvalue())
    notes = [line for line in lines if "case 4 diverged" in line]
    assert notes == ["note: case 4 diverged"], lines
    assert any("10/10" in line for line in lines)


def test_without_a_bar_it_is_a_plain_stream_handler():
    stream = io.StringIO()
    handler = BarSafeHandler(stream)
    handler.emit(logging.makeLogRecord({"msg": "hello", "levelno": logging.INFO}))
    assert stream.getvalue() == "hello\n"


def test_the_command_line_uses_it():
    handler = configure_logging()
    try:
        assert isinstance(handler, BarSafeHandler)
    finally:
        logging.getLogger("holoforce").removeHandler(handler)


def test_a_worker_process_writes_its_own_line_and_no_bar(monkeypatch):
    """In a sweep's worker (another pid) the inherited copy of the parent's bar is never drawn:
    the note replaces the bar's line (a carriage return first) and ends it."""
    stream = io.StringIO()
    handler = BarSafeHandler(stream)
    handler.setFormatter(logging.Formatter("note: %(message)s"))
    with tqdm(total=3, file=stream, ascii=True) as bar:
        bar.update(1)
        drawn = stream.getvalue()
        monkeypatch.setattr("holoforce.cli.messages.os.getpid", lambda: handler.pid + 1)
        handler.emit(logging.makeLogRecord({"msg": "from a worker", "levelno": logging.INFO}))
        monkeypatch.undo()
        assert stream.getvalue() == drawn + "\rnote: from a worker\n"
