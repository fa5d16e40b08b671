"""The Panda showcases on MuJoCo beside the ideal plant (a 2 s cut of rfc/0013's 10 s table).

``panda_wipe_plane`` (a moving plane, m = 1) and ``panda_slot_line`` (two normals, m = 2) run
for 2 s on both engines at the default contact (solref 2 ms); metrics after the 1 s
transient. The band is the issue's for the paper example, 25 % of the ideal plant's value, on
RMS e_m, RMS λ̃ and peak τ. Why it is expected to hold: on these surfaces the law presses
throughout (|λd| ≥ 3 N on every normal), so the contact never opens and MuJoCo differs from the
ideal plant only by the contact's compliance (µm of penetration) and by the joint friction's
model (MuJoCo's frictionloss at the break-away level F_c + F_s against Karnopp's stick-slip
with a Stribeck term). In the 10 s runs of rfc/0013 the engines differ by at most 0.6 % on
these metrics (the largest force error, not tested here, by up to 30 %: single stick-slip or
grazing events). The band is wide against 0.6 % so that it catches a broken engine (a wrong
force sign or mapping, a lost contact, a wrong robot), not the friction models' detail.
And the tool stays on the surface: no lift-off after the first contact, penetration < 10 µm.
"""

import warnings

import pytest

from holoforce.outputs.summary import summarize
from holoforce.simulation import simulate

pytest.importorskip("mujoco")
pytestmark = pytest.mark.validation

EXAMPLES = ("panda_wipe_plane", "panda_slot_line")
DURATION = 2.0
METRICS = ("rms_e_m_after", "rms_lam_err_after", "peak_tau")
BAND = 0.25


def _summary(name: str, engine: str) -> dict:
    overrides = {"simulation.duration": DURATION, "plant.engine": engine}
    with warnings.catch_warnings():  # the start is projected onto the true surface
        warnings.simplefilter("ignore")
        log = simulate(name, overrides=overrides)
    return summarize(log)


@pytest.fixture(scope="module", params=EXAMPLES)
def runs(request):
    name = request.param
    return name, _summary(name, "ideal"), _summary(name, "mujoco")


def test_the_mujoco_run_is_within_the_band_of_the_ideal_plant(runs):
    name, ideal, mujoco = runs
    assert ideal["diverged"] is None and mujoco["diverged"] is None
    for key in METRICS:
        deviation = abs(mujoco[key] - ideal[key]) / ideal[key]
        assert deviation <= BAND, f"{name} {key}: {mujoco[key]:.4g} against {ideal[key]:.4g}"


def test_the_tool_stays_on_the_surface(runs):
    name, _, mujoco = runs
    contact = mujoco["contact"]
    assert contact["first_contact"] < 0.01, name
    assert contact["lift_offs"] == 0 and contact["time_without_contact"] == 0.0, name
    assert 0.0 < mujoco["max_phi"] < 1e-5, name
