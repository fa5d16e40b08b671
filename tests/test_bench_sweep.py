"""benchmarks/bench_sweep.py: the library's notes said once per bench run, not once per worker."""

import logging
import sys
from pathlib import Path

from holoforce.sweep.engines import LocalEngine

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_sweep


def say_a_note_and_a_warning(case):
    """In a pool worker: what a case's build says (picklable, module level)."""
    log = logging.getLogger("holoforce.simulation.plant")
    log.info("initial state projected (a note)")
    log.warning("a warning of case %s", case)
    return case


def test_workers_forked_within_do_not_repeat_the_notes(capfd):
    logger = logging.getLogger("holoforce")
    handler = logging.StreamHandler(sys.stderr)
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        say_a_note_and_a_warning(0)  # the first build, in this process: the note is said
        with bench_sweep.notes_said_once(), LocalEngine(2) as engine:
            done = sorted(c for c, _ in engine.imap_unordered(say_a_note_and_a_warning, [1, 2]))
        after = logger.level
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
    err = capfd.readouterr().err
    assert done == [1, 2]
    assert err.count("initial state projected") == 1
    assert "a warning of case 1" in err and "a warning of case 2" in err
    assert after == logging.INFO  # the level is given back
