"""The progress bar of a run: one bar per run, in a terminal and in a log file alike."""

from __future__ import annotations

import holoforce as hf
from holoforce.simulation.progress import ProgressBar

SHORT = {"simulation.duration": 0.05}


def test_a_run_leaves_one_bar_when_stderr_is_not_a_terminal(capsys):
    """capsys is not a tty: tqdm writes every refresh; a second bar would start at 0 % again."""
    hf.simulate("paper_two_link", progress=True, overrides=SHORT)
    err = capsys.readouterr().err
    assert err.count("  0%|") == 1, err
    assert err.count("100%|") == 1, err
    assert "0.05/0.05 s" in err


def test_the_end_reported_again_draws_no_new_bar(capsys):
    bar = ProgressBar()
    for t in (0.0, 0.5, 1.0, 1.0):
        bar(t, 1.0)
    bar.close()
    err = capsys.readouterr().err
    assert err.count("  0%|") == 1 and err.count("100%|") == 1, err
    bar(0.0, 2.0)  # a second run through the same callable gets its own bar
    bar(2.0, 2.0)
    again = capsys.readouterr().err
    assert again.count("  0%|") == 1 and "2.00/2.00 s" in again, again
