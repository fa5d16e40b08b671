"""Run metrics: RMS and max of e_m and λ̃ (whole run, after the transient), torques, θ̂, φ."""

import json

import numpy as np
import pytest

from holoforce.exceptions import LogError
from holoforce.outputs.summary import format_summary, summarize, write_summary
from holoforce.simulation.log import REQUIRED, Log


def synthetic(N=4001, T=4 * np.pi, transient=None):
    t = np.linspace(0, T, N)
    e = np.sin(t)[:, None]  # RMS over whole periods: 1/√2
    lam = 5 + np.zeros((N, 1))
    lam_d = lam + np.where(t < np.pi, 3.0, 0.5 * np.cos(t))[:, None]
    tau = np.column_stack([2 * np.cos(t), -7 * (t > 1) * np.ones(N)])
    theta = np.column_stack([t, 2 * t])
    phi = 1e-12 * np.sin(3 * t)[:, None]
    meta = {"wall_time": 2.0, "scenario_name": "synthetic"}
    if transient is not None:
        meta["transient"] = transient
    return Log(
        t=t, q=np.zeros((N, 2)), dq=np.zeros((N, 2)), lam=lam, lam_d=lam_d, q1d=np.zeros((N, 1)),
        dq1d=np.zeros((N, 1)), tau=tau, theta_hat=theta, e_m=e, s=e, e_f=np.zeros((N, 1)),
        phi=phi, meta=meta,
    )  # fmt: skip


def test_metrics_of_known_signals():
    log = synthetic()
    s = summarize(log, transient=np.pi)
    assert s["rms_e_m"] == pytest.approx(1 / np.sqrt(2), rel=1e-6)
    assert s["max_e_m"] == pytest.approx(1.0, rel=1e-6)
    assert s["rms_e_m_after"] == pytest.approx(1 / np.sqrt(2), rel=1e-3)  # 1.5 periods
    assert s["max_lam_err"] == pytest.approx(3.0)
    assert s["max_lam_err_after"] == pytest.approx(0.5, rel=1e-6)
    assert s["rms_lam_err_after"] == pytest.approx(0.5 / np.sqrt(2), rel=1e-3)
    whole = np.sqrt((9 * np.pi + 0.25 * 1.5 * np.pi) / (4 * np.pi))
    assert s["rms_lam_err"] == pytest.approx(whole, rel=1e-3)
    assert s["peak_tau_per_joint"] == pytest.approx([2.0, 7.0])
    assert s["peak_tau"] == pytest.approx(7.0)
    assert s["theta_hat_final"] == pytest.approx([4 * np.pi, 8 * np.pi])
    assert s["max_phi"] == pytest.approx(1e-12, rel=1e-3)
    assert s["wall_time"] == 2.0
    assert s["realtime_factor"] == pytest.approx(4 * np.pi / 2.0)
    assert s["transient"] == pytest.approx(np.pi)
    assert s["scenario"] == "synthetic"


def test_the_transient_comes_from_the_log_when_not_given():
    assert summarize(synthetic(transient=2.5))["transient"] == 2.5
    assert summarize(synthetic())["transient"] == 1.0


def test_bad_transients():
    s = summarize(synthetic(), transient=20.0)  # longer than the run: no "after" metrics
    assert s["rms_e_m_after"] is None and s["max_lam_err_after"] is None
    assert s["rms_e_m"] == pytest.approx(1 / np.sqrt(2), rel=1e-6)
    assert "whole run" in format_summary(s)
    with pytest.raises(LogError, match="non-negative"):
        summarize(synthetic(), transient=-1.0)


def test_no_estimates():
    log = synthetic()
    log.theta_hat = np.zeros((len(log), 0))
    assert summarize(log)["theta_hat_final"] == []


def test_written_atomically_as_json(tmp_path):
    s = summarize(synthetic())
    path = write_summary(s, tmp_path / "out" / "summary.json")
    assert json.loads(path.read_text()) == json.loads(json.dumps(s))
    assert [p.name for p in path.parent.iterdir()] == ["summary.json"]


def test_format_is_short_and_has_the_key_numbers():
    s = summarize(synthetic(), transient=np.pi)
    text = format_summary(s)
    assert len(text.splitlines()) <= 6
    assert f"{s['max_e_m_after']:.4g}" in text
    assert f"{s['rms_lam_err_after']:.4g}" in text
    assert "7" in text and "real-time factor" in text


def test_the_printed_rms_and_max_are_of_the_same_norm_with_units():
    log = synthetic()
    e = np.tile([0.3, 0.4], (len(log.t), 1))  # ‖e_m‖ = 0.5 at every t, components ≤ 0.4
    log = Log(**{k: getattr(log, k) for k in REQUIRED if k not in ("e_m", "s", "q1d", "dq1d",
              "q", "dq", "tau")}, q=np.zeros((len(log.t), 3)), dq=np.zeros((len(log.t), 3)),
              tau=np.zeros((len(log.t), 3)), q1d=e, dq1d=e, e_m=e, s=e,
              meta={**log.meta, "joint_types": ["JointModelRZ", "JointModelPX", "JointModelRY"],
                    "partition": {"q1": [0, 2], "q2": [1]}})  # fmt: skip
    s = summarize(log, transient=1.0)
    assert s["max_norm_e_m"] == pytest.approx(0.5) and s["rms_e_m"] == pytest.approx(0.5)
    assert s["max_e_m"] == pytest.approx(0.4)
    assert s["e_m_unit"] == "rad"
    text = format_summary(s)
    assert "‖e_m‖ (after 1 s): RMS 0.5 rad, max 0.5 rad" in text
    assert "‖λ̃‖" in text and " N," in text and "(N·m)" in text
    meta = {**log.meta, "partition": {"q1": [0, 1], "q2": [2]}}
    assert summarize(Log(**{k: getattr(log, k) for k in REQUIRED}, meta=meta))["e_m_unit"] == (
        "rad, m"
    )


def test_the_contact_line_says_when_the_tool_first_touched():
    """A run that leaves the surface at once and touches it late (the paper example on MuJoCo
    with λd = 1 N) must not read as "0.03 s without contact" alone."""
    s = summarize(synthetic())
    late = {"first_contact": 0.971, "lift_offs": 1, "impacts": 0, "lift_off_times": [0.974],
            "impact_times": [], "time_without_contact": 0.026}  # fmt: skip
    text = format_summary({**s, "contact": late})
    assert "contact: first at 0.971 s, then 1 lift-offs, 0 impacts, 0.026 s" in text
    never = {**late, "first_contact": None}
    assert "contact: never touched the surface" in format_summary({**s, "contact": never})
    assert "contact" not in format_summary(s)  # the ideal plant: no contact line


@pytest.mark.parametrize("transient", [4 * np.pi, 4 * np.pi - 1e-4])
def test_a_run_no_longer_than_its_transient_has_no_after_metrics(transient):
    """duration = transient (the last sample only is at t ≥ transient), or a transient that
    leaves one sample: no metric is computed from a single sample."""
    s = summarize(synthetic(), transient=transient)
    after = [k for k in s if k.endswith("_after")]
    assert len(after) == 7 and all(s[k] is None for k in after)
    assert "whole run" in format_summary(s)
    assert s["rms_e_m_after"] is None
    two = summarize(synthetic(), transient=4 * np.pi - 0.005)  # the last two samples
    assert two["max_e_m_after"] == pytest.approx(abs(np.sin(4 * np.pi - np.pi / 1000)), rel=1e-6)


def test_the_summary_has_exactly_its_declared_keys():
    from holoforce.outputs.summary import SUMMARY_KEYS

    keys = set(summarize(synthetic(), transient=1.0))
    assert keys == set(SUMMARY_KEYS) - {"contact"}  # "contact": MuJoCo runs only


def _force_log(error: float, extension: str | None = "none"):
    """A 4 s log whose λ̃ is ``error`` N on a 10 N target, with its scenario's force extension."""
    N = 401
    t = np.linspace(0.0, 4.0, N)
    lam_d = np.full((N, 1), 10.0)
    z = np.zeros((N, 1))
    meta = {"scenario_name": "f", "transient": 1.0}
    if extension is not None:
        meta["scenario"] = {"controller": {"kind": "paper", "force_extension": extension}}
    return Log(
        t=t, q=np.zeros((N, 2)), dq=np.zeros((N, 2)), lam=lam_d - error, lam_d=lam_d,
        q1d=z, dq1d=z, tau=np.zeros((N, 2)), theta_hat=np.zeros((N, 1)), e_m=z, s=z, e_f=z,
        phi=z, meta=meta,
    )  # fmt: skip


def test_a_missed_force_is_said_with_the_extensions_that_fix_it():
    from holoforce.outputs.summary import FORCE_ERROR_SHARE, force_error_note

    s = summarize(_force_log(7.0))
    assert s["rms_lam_d_after"] == pytest.approx(10.0)
    assert s["force_error_share"] == pytest.approx(0.7)
    assert s["force_extension"] == "none"
    note = force_error_note(s)
    assert note is not None and "70 %" in note
    assert 'controller.force_extension = "integral"' in note and "normal_adaptive" in note
    assert "docs/force-extensions.md" in note
    assert note in format_summary(s)
    small = summarize(_force_log(0.5 * FORCE_ERROR_SHARE * 10.0))
    assert force_error_note(small) is None
    assert "force misses" not in format_summary(small)
    # a run that already uses an extension is not told to use one
    ext = force_error_note(summarize(_force_log(7.0, "integral")))
    assert ext is not None and '"integral"' in ext and "removes most of it" not in ext


def test_the_quoted_effect_is_the_documented_measurement():
    """force_error_note's figures are the table of docs/force-extensions.md (one measurement)."""
    from pathlib import Path

    from holoforce.outputs.summary import EXTENSION_EFFECT

    page = (Path(__file__).resolve().parent.parent / "docs" / "force-extensions.md").read_text(
        encoding="utf-8"
    )
    table = page[page.index("## Measured on one plant") :]
    start = f"| `{EXTENSION_EFFECT['example']}` |"
    row = next(line for line in table.splitlines() if line.startswith(start))
    for option in ("none", "normal_adaptive", "integral"):
        assert f"{EXTENSION_EFFECT[option]:.3g}" in row, (option, row)
