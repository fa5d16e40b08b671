"""The force extensions' targets (issue #18, rfc/0015-force-extensions.md) on the Panda plane.

* panda_plane with the integral or the normal_adaptive extension: RMS λ̃ after 1 s ≤ 0.5 N (the
  paper's law leaves ≈ 7 N), with RMS e_m ≤ 1.5× the paper law's (composite: only its λ̃);
* no divergence at the worst corner of the swept uncertainty set;
* ``force_extension = "none"``: every log array bit-identical to the run made without the key.

The runs are 4 s (the scenario's 10 s cost ≈ 90 CPU-s each); the metrics after 1 s.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from holoforce.outputs.summary import summarize
from holoforce.simulation import build_simulation
from holoforce.simulation.log import REQUIRED

pytestmark = pytest.mark.validation

PANDA = "examples/panda_plane.toml"
DURATION = 4.0

#: The worst corner of the swept set (rfc/0015): +20 % mass, 1 kg payload, +2 cm, +4° tilt.
CORNER = {
    "plant.mass_scale": 1.2,
    "plant.payload": ["panda_link7", 1.0, [0.0, 0.0, 0.15]],
    "constraint.overrides.uncertainty.offset": 0.02,
    "constraint.overrides.uncertainty.tilt_deg": 4.0,
}


def run(scenario, overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_simulation(scenario, overrides=overrides).run()


class PandaRuns(dict):
    """The 4 s panda_plane run of each extension, made when a test first asks for it (so that
    ``-k normal_adaptive`` runs only that option and the paper's law)."""

    def __missing__(self, ext: str):
        self[ext] = run(PANDA, {"simulation.duration": DURATION, "controller.force_extension": ext})
        return self[ext]


@pytest.fixture(scope="module")
def panda_runs():
    return PandaRuns()


def metrics(log):
    """RMS ‖e_m‖ and RMS λ̃ after the scenario's 1 s transient (summary.json's)."""
    s = summarize(log)
    return s["rms_e_m_after"], s["rms_lam_err_after"]


def test_the_paper_law_leaves_the_normal_model_error_in_the_force(panda_runs):
    e_m, lam = metrics(panda_runs["none"])
    assert lam > 5.0  # ≈ 0.71 of the ≈ 10 N normal error of the mass and payload errors
    assert e_m < 5e-3


@pytest.mark.parametrize("extension", ["integral", "normal_adaptive"])
def test_extension_meets_the_targets(panda_runs, extension):
    e_m0, _ = metrics(panda_runs["none"])
    e_m, lam = metrics(panda_runs[extension])
    assert lam <= 0.5, f"RMS λ̃ after 1 s = {lam:.3g} N"
    assert e_m <= 1.5 * e_m0, f"RMS e_m = {e_m:.3g} rad against the paper law's {e_m0:.3g}"


def test_composite_learns_the_normal_error_at_a_cost_in_motion(panda_runs):
    """The composite update drives λ̃ below the target; it does NOT meet the e_m target on this
    run (rfc/0015: learning from one normal equation moves θ̂ in directions the motion rows
    see), so only its bounded cost is held here."""
    e_m0, _ = metrics(panda_runs["none"])
    e_m, lam = metrics(panda_runs["composite"])
    assert lam <= 0.5, f"RMS λ̃ after 1 s = {lam:.3g} N"
    assert e_m < 5.0 * e_m0


def test_normal_adaptive_keeps_its_estimate_inside_the_projection(panda_runs):
    """θ̂_n stays inside |θ̂_n,i| < M_i + ε, and its feedforward η carries the normal error
    that the paper's law leaves in the force (≈ 10 N of the mass and payload errors)."""
    log = panda_runs["normal_adaptive"]
    M, eps = log.records.theta_bounds, log.records.law.gains.epsilon
    assert np.all(np.max(np.abs(log.extra["theta_hat_normal"]), axis=0) < M + eps)
    eta = log.extra["normal_feedforward"][log.t >= 1.0]
    assert 5.0 < np.mean(np.abs(eta)) < 20.0


@pytest.mark.parametrize("extension", ["integral", "composite", "normal_adaptive"])
def test_no_divergence_at_the_worst_corner_of_the_swept_set(extension):
    log = run(PANDA, {"simulation.duration": 2.0, "controller.force_extension": extension,
                      **CORNER})  # fmt: skip
    assert log.t[-1] == pytest.approx(2.0)
    assert np.isfinite(log.tau).all() and np.max(np.abs(log.phi)) < 1e-6
    _, lam = metrics(log)
    assert lam < 2.0


@pytest.mark.parametrize(
    ("scenario", "duration"), [(None, 1.0), (PANDA, 0.05)], ids=["paper", "panda_plane"]
)
def test_force_extension_none_is_bit_identical(scenario, duration):
    base = {"simulation.duration": duration}
    plain = run(scenario, base)
    none = run(scenario, {**base, "controller.force_extension": "none"})
    for name in REQUIRED:
        assert np.array_equal(getattr(plain, name), getattr(none, name)), name
    assert plain.extra.keys() == none.extra.keys()
    for name in plain.extra:
        assert np.array_equal(plain.extra[name], none.extra[name]), name
