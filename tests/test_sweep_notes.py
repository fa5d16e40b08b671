"""A sweep's notes (holoforce.sweep.notes): each case's kept apart, said once per sweep."""

import logging
import threading

from holoforce.sweep.notes import aggregate_notes
from holoforce.sweep.runner import FunctionRunner
from holoforce.sweep.spec import Case


def test_notes_that_differ_in_their_numbers_are_one_line_with_the_ranges():
    notes = [
        "q [0.524, 0.913] -> [0.524, 0.868] (max change 0.0446) on 'wall_2'",
        "other note 3",
        "q [0.524, 0.913] -> [0.524, 0.87] (max change 4.1e-2) on 'wall_2'",
        "q [0.524, 0.913] -> [0.524, -0.1] (max change 0.0446) on 'wall_2'",
    ]
    assert aggregate_notes(notes) == [
        "q [0.524, 0.913] -> [0.524, -0.1…0.87] (max change 4.1e-2…0.0446) on 'wall_2' (3 cases)",
        "other note 3",
    ]
    assert aggregate_notes(["same 1", "same 1"]) == ["same 1 (2 cases)"]
    assert aggregate_notes([]) == []


def test_a_case_keeps_its_own_notes_apart_from_other_threads(caplog):
    barrier = threading.Barrier(2)

    def noisy(overrides):
        log = logging.getLogger("holoforce.simulation.plant")
        log.info("note of %s", overrides["x"])
        barrier.wait(timeout=10)  # both cases record at once
        log.info("again %s", overrides["x"])
        return {}

    runner, results = FunctionRunner(noisy), {}
    cases = [Case(index=i, params={"x": i}, overrides={"x": i}, seed=0) for i in range(2)]
    with caplog.at_level(logging.INFO, logger="holoforce"):
        threads = [threading.Thread(target=lambda c=c: results.update({c.index: runner(c)}))
                   for c in cases]  # fmt: skip
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        logging.getLogger("holoforce.simulation.plant").info("not a case's")
    assert results[0].notes == ("note of 0", "again 0")
    assert results[1].notes == ("note of 1", "again 1")
    assert [r.getMessage() for r in caplog.records] == ["not a case's"]  # the cases' held back
