"""The sweep's L2-criterion metric: defined for the paper's law, NaN for other controllers."""

import math
import os
import warnings
from pathlib import Path

import pytest

from holoforce.simulation import simulate
from holoforce.sweep.metrics import l2_margin


@pytest.fixture(scope="module")
def short_paper_log():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate("paper_two_link", overrides={"simulation.duration": 0.3})


def test_l2_margin_of_the_paper_law_is_finite_and_nonnegative(short_paper_log):
    margin = l2_margin(short_paper_log)["l2_margin"]
    assert math.isfinite(margin)
    assert margin >= 0.0


def test_l2_margin_is_nan_for_a_controller_without_estimates():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = simulate(
            "paper_two_link",
            overrides={"simulation.duration": 0.05, "controller.kind": "computed_torque"},
        )
    assert math.isnan(l2_margin(log)["l2_margin"])


def test_the_margin_is_the_full_criterions_with_or_without_the_runs_simulation():
    from holoforce.outputs.criterion import l2_criterion_of_run
    from holoforce.simulation import build_simulation

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation("paper_two_link", overrides={"simulation.duration": 0.3})
        log = sim.run()
    full = l2_criterion_of_run(log, sim)  # M_r at every logged time
    assert l2_margin.takes_simulation
    assert l2_margin(log, sim)["l2_margin"] == pytest.approx(full.min_margin, rel=1e-12)
    assert l2_margin(log)["l2_margin"] == pytest.approx(full.min_margin, rel=1e-12)


def test_the_margin_of_a_sweep_case_imports_no_plotting():
    """Each worker of a sweep computes it: importing matplotlib there cost seconds a worker."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from holoforce.resources import data_dir\n"
        "from holoforce.simulation import build_simulation\n"
        "from holoforce.sweep.metrics import l2_margin\n"
        "sim = build_simulation(data_dir('examples') / 'paper_two_link.toml',"
        " {'simulation.duration': 0.05, 'simulation.transient': 0.0})\n"
        "margin = l2_margin(sim.run(), sim)['l2_margin']\n"
        "print(margin == margin, 'matplotlib' in sys.modules)\n"
    )
    root = str(Path(__file__).resolve().parents[1])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": root}, check=True)  # fmt: skip
    assert out.stdout.split() == ["True", "False"]
