"""holoforce.outputs.force_analysis: the exact split of the normal error z = f − λ into its
sources on a short run, the force loop's prediction, and the plain-words reading."""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from holoforce.outputs.force_analysis import (
    SOURCES,
    commanded_force,
    force_error_sources,
    force_loop_prediction,
    normal_error_split,
    plain_reading,
)
from holoforce.scenario import load_scenario
from holoforce.simulation import build_simulation


def _short_run(extension: str):
    """The paper's example for 1.5 s at h = 2 ms with a force extension."""
    overrides = {
        "simulation.duration": 1.5,
        "simulation.step": 2e-3,
        "simulation.transient": 0.5,
        "controller.force_extension": extension,
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(load_scenario(None, overrides=overrides))
        return sim, sim.run()


@pytest.fixture(scope="module")
def integral_run():
    return _short_run("integral")


@pytest.fixture(scope="module")
def normal_run():
    return _short_run("normal_adaptive")


def test_the_split_is_exact(integral_run):
    sim, log = integral_run
    split = normal_error_split(log, sim, max_samples=200)
    z = split["z"]
    total = sum(split[name] for name in SOURCES)
    np.testing.assert_allclose(total, z, atol=1e-9 * np.max(np.abs(z)))
    assert np.max(np.abs(split["residual"])) < 1e-9 * np.max(np.abs(z))
    # z = λ̃ + kf e_f + η of (21) with the integral's η
    k = np.searchsorted(log.t, split["t"])
    lam_tilde = (log.lam_d - log.lam)[k]
    eta = log.extra["force_integral"][k]
    np.testing.assert_allclose(z, lam_tilde + 20.0 * log.e_f[k] + eta, atol=1e-12)


def test_commanded_force_adds_the_integral(integral_run):
    _, log = integral_run
    f = commanded_force(log)
    np.testing.assert_array_equal(f, log.lam_d + 20.0 * log.e_f + log.extra["force_integral"])


def test_sources_shares_sum_to_one_and_the_loop_predicts_the_force_error(integral_run):
    sim, log = integral_run
    numbers = force_error_sources(log, sim)
    shares = sum(s["share"] for s in numbers["sources"].values())
    assert shares == pytest.approx(1.0, abs=1e-9)
    assert numbers["static_gain"] == [0.0]  # the integral loop
    assert numbers["force_extension"] == "integral"
    # the linear loop of force_extension's docstring reads the measured λ̃ from z
    assert numbers["predicted_rms"] == pytest.approx(numbers["rms_lam_err"], rel=0.05)
    text = "\n".join(plain_reading(numbers))
    assert "static gain 0" in text and "Largest source" in text


def test_normal_adaptive_feedforward_is_in_the_commanded_force_and_the_split_stays_exact(
    normal_run,
):
    """f = λd + kf e_f + η with η = −Y_n(θ̂_n − θ̂) logged; z = f − λ still splits exactly, and
    the paper's loop run on z − η predicts the measured λ̃."""
    sim, log = normal_run
    eta = log.extra["normal_feedforward"]
    np.testing.assert_array_equal(commanded_force(log), log.lam_d + 20.0 * log.e_f + eta)
    split = normal_error_split(log, sim, max_samples=200)
    assert np.max(np.abs(split["residual"])) < 1e-9 * np.max(np.abs(split["z"]))
    numbers = force_error_sources(log, sim)
    assert numbers["force_extension"] == "normal_adaptive"
    assert numbers["predicted_rms"] == pytest.approx(numbers["rms_lam_err"], rel=0.05)
    assert "z − η" in "\n".join(plain_reading(numbers))


def _meta(extension: str) -> SimpleNamespace:
    gains = {"kf": 20.0, "Lambda_f": [[10.0]], "gamma": 2.0, "ki_f": 20.0}
    describe = {"gains": gains, "options": {"force_extension": extension}}
    return SimpleNamespace(meta={"controller": {"kind": "paper", "describe": describe}})


@pytest.mark.parametrize(("extension", "static"), [("none", 50.0 / 70.0), ("integral", 0.0)])
def test_force_loop_static_gain(extension, static):
    """A constant z: the paper's loop leaves a/(a + kf) of it in λ̃, the integral loop none."""
    t = np.linspace(0.0, 3.0, 3001)
    z = np.full((len(t), 1), 7.0)
    lam_tilde = force_loop_prediction(_meta(extension), z, t)
    assert lam_tilde[0, 0] == pytest.approx(7.0)  # e_f(0) = η(0) = 0: all of z at first
    assert lam_tilde[-1, 0] == pytest.approx(static * 7.0, abs=1e-6)
