"""The markdown of report.md (holoforce.outputs.report): the contact section of a run."""

import numpy as np

from holoforce.outputs.report import contact_section
from holoforce.outputs.summary import contact_events


def test_no_contact_engine_no_section():
    assert contact_section(None) == []


def test_lift_offs_and_impacts_are_listed():
    t = np.linspace(0.0, 1.0, 11)
    contact = np.array([0, 1, 1, 1, 0, 0, 1, 1, 0, 1, 1], dtype=float)[:, None]
    events = contact_events(t, contact)
    text = "\n".join(contact_section(events))
    assert "## Contact (MuJoCo engine)" in text
    assert f"| lift-offs | {events['lift_offs']} |" in text
    assert f"| impacts | {events['impacts']} |" in text
    assert events["lift_offs"] == 2 and events["impacts"] == 2
    for x in events["lift_off_times"]:
        assert f"{x:.3f}" in text


def _claims(phi_after: float, meta: dict, rms_force: float = 0.3) -> dict:
    """The claims of a run as run_claims returns them, for the table's constraint and force rows."""
    from holoforce.outputs.claims import constraint_criterion

    return {
        "transient": 1.0,
        "motion": {"e_m0": 0.1, "max_after": 1e-3, "rms_after": 1e-3, "max_last_2s": 1e-4,
                   "rms_last_2s": 1e-4},
        "force": {"max_after": rms_force, "rms_after": rms_force, "lemma3": None},
        "projection": None,
        "constraint": {"max_phi": phi_after, "max_phi_after": phi_after,
                       "criterion": constraint_criterion(meta)},
        "criterion": None,
    }  # fmt: skip


def _constraint_row(text: str) -> str:
    return next(line for line in text.splitlines() if "holds" in line and "φ_true" in line)


def test_a_compliant_contact_is_judged_by_its_own_scale():
    """MuJoCo's 1.45 µm penetration is the soft contact doing its job (w = 1 mm), while the
    ideal constraint's 1.45 µm drift fails its 1 µm."""
    from holoforce.outputs.report import _claims_section

    solimp = [0.9, 0.95, 0.001, 0.5, 2.0]
    mujoco = {"scenario": {"plant": {"engine": "mujoco", "mujoco": {"solimp": solimp}}}}
    soft = _constraint_row("\n".join(_claims_section(_claims(1.45e-6, mujoco))))
    assert "impedance width" in soft and "solimp" in soft and soft.endswith("holds |")
    rigid = _constraint_row("\n".join(_claims_section(_claims(1.45e-6, {}))))
    assert "1 µm" in rigid and "fails" in rigid
    deep = _constraint_row("\n".join(_claims_section(_claims(2e-3, mujoco))))
    assert "fails" in deep


def test_a_large_force_error_is_not_just_bounded():
    from holoforce.outputs.report import _claims_section

    big = "\n".join(_claims_section(_claims(0.0, {}, rms_force=7.0), share=0.7))
    assert "but large: 70 % of λd" in big
    small = "\n".join(_claims_section(_claims(0.0, {}, rms_force=0.3), share=0.05))
    assert "but large" not in small
