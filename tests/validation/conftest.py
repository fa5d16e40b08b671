"""Shared pieces of the validation suite: the paper's scenario, built and run once per session.

The closed-form model (``paper_closed_form``) sits beside these tests and imports nothing of
holoforce; ``framework_runs`` builds the framework's side through its public API.

Long runs are session fixtures so that the claims, the report and the baselines share them;
every test that uses one is marked ``validation``.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from framework_runs import BASELINES, paper_scenario  # noqa: E402

from holoforce.simulation import build_simulation  # noqa: E402


@pytest.fixture(scope="session")
def paper_sim():
    """The default scenario, built (not run)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_simulation(paper_scenario())


@pytest.fixture(scope="session")
def default_log():
    """The default run of examples/paper_two_link.toml: 10 s at h = 1 ms (the paper's Fig. 2–6).

    About 25–40 s of wall time on the 2-core CI machine; shared by the claims, the criterion
    and the report tests.
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_simulation(paper_scenario()).run()


@pytest.fixture(scope="session")
def baseline_logs():
    """The three baselines on the same scenario, 10 s at h = 2 ms (their metrics move by < 1 %
    between 2 ms and 1 ms, rfc/0007-validation.md; the comparisons tested differ by 4–6×)."""
    logs = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for kind in BASELINES:
            scn = paper_scenario({"controller.kind": kind, "simulation.step": 2e-3})
            logs[kind] = build_simulation(scn).run()
    return logs


@pytest.fixture
def rng():
    return np.random.default_rng(20040611)
