"""The sweep report: plots over the parameters, worst cases with commands that rerun them."""

import shlex

import matplotlib.image
import pytest

from holoforce.sweep.report import (
    PLOTS_DIR,
    REPORT_FILE,
    choose_metrics,
    metric_columns,
    rank_metric,
    rerun_command,
    worst_rows,
    write_report,
)
from holoforce.sweep.results import make_row
from holoforce.sweep.runner import CaseResult
from holoforce.sweep.spec import SweepSpec, parse_assignment, parse_axis


def _sweep():
    spec = SweepSpec(
        [parse_axis("plant.l1=0.9:1.1:5"), parse_axis("controller.law=paper,pd")],
        seed=4,
        aliases={"plant.l1": "robot.perturbation.l1"},
        fixed={"simulation.duration": 0.5},
    )
    cases = spec.cases()
    rows = []
    for case in cases:
        l1 = case.params["plant.l1"]
        if case.index == 7:
            result = CaseResult(case.index, "failed", error="ProjectionError: out | of reach")
        elif case.index == 3:
            result = CaseResult(
                case.index, "diverged", error="DivergenceError: NaN", diverged_at=0.2
            )
        else:
            result = CaseResult(
                case.index,
                "ok",
                metrics={
                    "max_e_m_after": abs(l1 - 1.0) + 0.01 * case.index,
                    "peak_tau.0": 3.0,
                    "peak_tau.1": 1.0,
                    "other": 1.0,
                    "note": "x",
                },
            )
        rows.append(make_row(case, result))
    return spec, cases, rows


def test_metric_columns_and_choices():
    spec, _, rows = _sweep()
    available = metric_columns(rows, spec.keys)
    assert available == ["max_e_m_after", "peak_tau.0", "peak_tau.1", "other"]
    assert choose_metrics(available) == ["max_e_m_after", "peak_tau.0", "peak_tau.1"]
    assert choose_metrics(available, ["other"]) == ["other"]
    with pytest.warns(UserWarning, match="no metric 'nope'"):
        assert choose_metrics(available, ["nope", "other"]) == ["other"]
    assert rank_metric(available) == "max_e_m_after"
    assert rank_metric(["a", "b"]) == "a"
    with pytest.warns(UserWarning, match="rank by"):
        assert rank_metric(available, "nope") == "max_e_m_after"


def test_worst_rows_put_failures_first_then_the_largest_metric():
    _, _, rows = _sweep()
    worst = worst_rows(rows, "max_e_m_after", 4)
    assert [r["case"] for r in worst[:2]] == [3, 7]
    ok = [r for r in rows if r["status"] == "ok"]
    top = sorted(ok, key=lambda r: r["max_e_m_after"], reverse=True)[:2]
    assert [r["case"] for r in worst[2:]] == [r["case"] for r in top]


def test_the_rerun_command_carries_every_override_exactly():
    _, cases, _ = _sweep()
    case = cases[5]
    command = rerun_command("examples/paper two link.toml", case, out="runs/case_5")
    words = shlex.split(command)
    assert words[:3] == ["holoforce", "run", "examples/paper two link.toml"]
    assert words[-2:] == ["--out", "runs/case_5"]
    sets = [words[i + 1] for i, w in enumerate(words) if w == "--set"]
    assert dict(parse_assignment(s) for s in sets) == case.overrides
    assert "robot.perturbation.l1" in dict(parse_assignment(s) for s in sets)  # the real key


def test_write_report_plots_numeric_parameters_and_lists_worst_cases(tmp_path):
    spec, cases, rows = _sweep()
    numeric = [a.key for a in spec.axes if a.numeric]
    assert numeric == ["plant.l1"]
    path = write_report(
        tmp_path,
        rows,
        cases,
        scenario="ex.toml",
        params=spec.keys,
        numeric_params=numeric,
        worst=3,
    )
    assert path == tmp_path / REPORT_FILE
    pngs = sorted(p.name for p in (tmp_path / PLOTS_DIR).iterdir())
    assert pngs == ["plant.l1.png"]
    image = matplotlib.image.imread(tmp_path / PLOTS_DIR / "plant.l1.png")
    assert image.shape[0] > 200 and image.std() > 0  # a real picture, not blank
    text = path.read_text()
    assert "10 runs: 8 finished, 1 diverged, 1 failed." in text
    assert "ProjectionError: out \\| of reach" in text
    assert text.count("holoforce run ex.toml") == 3
    assert rerun_command("ex.toml", cases[3], out="runs/sweep_case_3") in text
    assert "![plant.l1](plots/plant.l1.png)" in text


def test_a_list_valued_parameter_groups_the_curves_of_a_numeric_one(tmp_path):
    """A grid over a number and a list-valued key (a payload [link, mass, com]): the list
    values are the curves' groups (they are not hashable as they are)."""
    spec = SweepSpec(
        [
            parse_axis("plant.mass_scale=1.0,1.2"),
            parse_axis('plant.payload=["hand",0.1,[0.0,0.0,0.1]],["hand",1.0,[0.0,0.0,0.1]]'),
        ],
        seed=1,
    )
    cases = spec.cases()
    rows = [
        make_row(c, CaseResult(c.index, "ok", metrics={"max_e_m_after": 0.01 * (c.index + 1)}))
        for c in cases
    ]
    write_report(
        tmp_path, rows, cases, scenario="ex.toml", params=spec.keys,
        numeric_params=["plant.mass_scale"],
    )  # fmt: skip
    assert (tmp_path / PLOTS_DIR / "plant.mass_scale.png").is_file()


def test_a_report_with_only_failures_still_writes(tmp_path):
    spec, cases, rows = _sweep()
    bad = [r for r in rows if r["status"] != "ok"]
    path = write_report(tmp_path, bad, cases, scenario="ex.toml", params=spec.keys)
    assert "2 runs: 0 finished, 1 diverged, 1 failed." in path.read_text()
    assert not (tmp_path / PLOTS_DIR).exists()


def test_sweep_axes_carry_units_where_known():
    from holoforce.sweep.report import axis_label

    assert axis_label("rms_lam_err_after") == "rms_lam_err_after [N]"
    assert axis_label("max_phi") == "max_phi [m]"
    assert axis_label("peak_tau_per_joint.1") == "peak_tau_per_joint.1 [N·m]"
    assert axis_label("simulation.step") == "simulation.step [s]"
    assert axis_label("plant.link_lengths.joint2") == "plant.link_lengths.joint2 [m]"
    assert axis_label("wall.amplitude") == "wall.amplitude"  # an alias: no unit guessed


@pytest.mark.parametrize(
    "key",
    [
        "constraint.amplitude",  # the alias of examples/paper_two_link.toml
        "constraint.overrides.uncertainty.motion.amplitude",  # a named definition's override
        "constraint.overrides.offset",
        "constraint.params.radius",  # a python kind's [constraint.params]
        "constraint.true.r",  # the expression kind's true and nominal tables
        "constraint.nominal.cx",
        "constraint.name",
    ],
)
def test_a_numeric_sweep_of_any_dotted_constraint_key_writes_its_report(tmp_path, key):
    """Issue #25 / #29 (4): the ``[constraint]`` table's keys are free (the kind checks them),
    so the axis has no unit to read, and no ``KeyError: 'check'`` after every case has run."""
    from holoforce.sweep.report import axis_label

    assert axis_label(key) == key
    spec = SweepSpec([parse_axis(f"{key}=0:0.02:3")], seed=1)
    cases = spec.cases()
    rows = [
        make_row(c, CaseResult(c.index, "ok", metrics={"max_e_m_after": 0.1 * (c.index + 1)}))
        for c in cases
    ]
    path = write_report(
        tmp_path, rows, cases, scenario="ex.toml", params=spec.keys, numeric_params=[key]
    )
    assert (tmp_path / PLOTS_DIR / f"{key}.png").is_file()
    assert "3 runs: 3 finished" in path.read_text()
