"""Plots of a run (holoforce.outputs.plots), the plot CLI and the run-outputs hook."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest
from matplotlib.figure import Figure

from holoforce.atomic import file_mode
from holoforce.cli import main
from holoforce.control.record import LawRecord
from holoforce.exceptions import LogError
from holoforce.outputs import plots
from holoforce.outputs.hooks import is_paper_run, write_run_outputs
from holoforce.outputs.plots import (
    PAPER_FIGURES,
    RUN_PLOTS,
    RunSeries,
    paper_figures,
    plot_run,
    save_figure,
)
from holoforce.scenario.simulation import SimulationSpec
from holoforce.simulation.log import Log
from holoforce.simulation.records import RunRecords

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
BOUNDS = [4.3075, 1.05, 1.05, 3.15, 0.4, 1.0]


def records(name, bounds=None, n1=1, names=(), max_residual=None) -> dict:
    """A log's ``meta["records"]``: a paper law with bounds M = ``bounds`` (r = len(bounds))."""
    law = None
    if bounds is not None:
        r = len(bounds)
        law = LawRecord.resolve("paper", {"M": list(bounds)}, None, (n1, 1, r), np.zeros(r))
    run = None if max_residual is None else SimulationSpec(max_residual=max_residual)
    return RunRecords(name=name, law=law, run=run, parameter_names=tuple(names)).to_table()


def synthetic_log(samples=201, q1_index=(0,), meta=None, seed=0) -> Log:
    """A run of n = 2 joints, m = 1 constraint, r = 6 parameters, with random-ish signals."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 4.0, samples)
    q = np.column_stack([0.8 + 0.5 * np.sin(t), 0.9 - 0.3 * np.cos(2 * t)])
    dq = np.gradient(q, t, axis=0)
    q1 = list(q1_index)
    lam_d = (5.0 + np.sin(t))[:, None]
    lam = lam_d + 0.2 * rng.standard_normal((samples, 1))
    theta = np.array([4, 1, 1, 3, 0, 0]) + np.outer(
        1 - np.exp(-t), [0.3, -0.05, 0.02, 0.1, 0.1, 0.2]
    )
    phi = 1e-8 * np.sin(3 * t)[:, None]
    phi[0] = 0.0  # an exact zero: the log-scale plot must still show a finite value
    base = {
        "partition": {"q1": q1, "q2": [i for i in range(2) if i not in q1]},
        "records": records("synthetic", BOUNDS),
    }
    return Log(
        t=t,
        q=q,
        dq=dq,
        lam=lam,
        lam_d=lam_d,
        q1d=q[:, q1] + 0.01,
        dq1d=dq[:, q1] - 0.02,
        tau=np.column_stack([30 * np.cos(t), 10 * np.sin(t)]),
        theta_hat=theta,
        e_m=np.full((samples, 1), 0.01),
        s=np.zeros((samples, 1)),
        e_f=np.zeros((samples, 1)),
        phi=phi,
        meta={**base, **(meta or {})},
    )


def _axes(fig: Figure):
    return [ax for ax in fig.axes if ax.get_visible()]


# --- what the figures show -----------------------------------------------------------------


@pytest.mark.parametrize("q1_index", [(0,), (1,)])
def test_tracking_plots_the_independent_joint_against_its_reference(q1_index):
    log = synthetic_log(q1_index=q1_index)
    run = RunSeries.from_log(log)
    fig = plots.figure_tracking(run)
    pos, vel = _axes(fig)
    j = q1_index[0]
    np.testing.assert_array_equal(pos.lines[0].get_ydata(), log.q[:, j])
    np.testing.assert_array_equal(pos.lines[1].get_ydata(), log.q1d[:, 0])
    np.testing.assert_array_equal(vel.lines[0].get_ydata(), log.dq[:, j])
    np.testing.assert_array_equal(vel.lines[1].get_ydata(), log.dq1d[:, 0])
    assert pos.get_ylabel() == "position (rad)"
    assert vel.get_ylabel() == "velocity (rad/s)"
    assert pos.get_xlabel() == vel.get_xlabel() == "time t (s)"


def test_force_plot_shows_lambda_lambda_d_and_the_force_error():
    log = synthetic_log()
    fig = plots.figure_force(RunSeries.from_log(log))
    left, right = _axes(fig)
    np.testing.assert_array_equal(left.lines[0].get_ydata(), log.lam[:, 0])
    np.testing.assert_array_equal(left.lines[1].get_ydata(), log.lam_d[:, 0])
    np.testing.assert_allclose(right.lines[0].get_ydata(), log.lam_d[:, 0] - log.lam[:, 0])
    assert left.get_ylabel() == "force (N)" and right.get_ylabel() == "force error (N)"


def test_estimates_draw_the_projection_bounds_dashed():
    """The default law (projection (11), ε = 0.5): the dashed lines at ±(M_i + ε)."""
    log = synthetic_log()
    fig = plots.figure_estimates(RunSeries.from_log(log))
    axes = _axes(fig)
    assert len(axes) == 6
    for i, ax in enumerate(axes):
        np.testing.assert_array_equal(ax.lines[0].get_ydata(), log.theta_hat[:, i])
        dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
        levels = sorted(float(ln.get_ydata()[0]) for ln in dashed)
        assert levels == pytest.approx([-BOUNDS[i] - 0.5, BOUNDS[i] + 0.5])


def test_estimates_without_bounds_in_meta_draw_no_bound():
    log = synthetic_log()
    log.meta["records"]["law"] = None
    fig = plots.figure_estimates(RunSeries.from_log(log))
    assert all(ln.get_linestyle() != "--" for ax in _axes(fig) for ln in ax.lines)


def test_torques_and_residual_have_units_and_the_residual_a_log_scale():
    log = synthetic_log()
    run = RunSeries.from_log(log)
    torque_axes = _axes(plots.figure_torques(run))
    assert [ax.get_ylabel() for ax in torque_axes] == ["torque (N·m)"] * 2
    np.testing.assert_array_equal(torque_axes[1].lines[0].get_ydata(), log.tau[:, 1])
    (res,) = _axes(plots.figure_residual(run))
    assert res.get_yscale() == "log"
    assert res.get_ylabel() == "residual |φ| (m or rad)"
    y = res.lines[0].get_ydata()  # 201 samples: one per bin, the bin's max (or the floor)
    assert np.all(np.isfinite(y)) and y[0] == plots.RESIDUAL_FLOOR
    np.testing.assert_allclose(y[1:], np.maximum(np.abs(log.phi[1:, 0]), plots.RESIDUAL_FLOOR))


def test_the_residual_is_the_running_maximum_against_the_runs_tolerance():
    log = synthetic_log(samples=2000, meta={"records": records("x", BOUNDS, max_residual=0.05)})
    run = RunSeries.from_log(log)
    (res,) = _axes(plots.figure_residual(run))
    t, peak = res.lines[0].get_xdata(), res.lines[0].get_ydata()
    assert len(t) == plots.RESIDUAL_BINS
    # each point is the largest |φ| of its bin of 5 samples, at the bin's last time
    np.testing.assert_array_equal(t, log.t[4::5])
    np.testing.assert_allclose(peak, np.abs(log.phi[:, 0]).reshape(-1, 5).max(axis=1))
    tolerance = [ln for ln in res.lines if ln.get_linestyle() == "--"]
    assert [float(ln.get_ydata()[0]) for ln in tolerance] == [0.05]
    labels = fig_labels(res.figure)
    assert any("simulation.max_residual" in label for label in labels)


def fig_labels(fig: Figure) -> list[str]:
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]


def _panda_like_log(samples=60) -> Log:
    """A 7-joint run with the standard parameterisation's names (3 bodies + friction)."""
    rng = np.random.default_rng(1)
    names = [f"j{b}.{p}" for b in (1, 2, 3) for p in ("m", "mcx", "Izz")]
    names += [f"j{b}.fv" for b in (1, 2, 3)]
    r, n, m = len(names), 7, 1
    t = np.linspace(0, 1, samples)
    q = rng.normal(size=(samples, n))
    return Log(
        t=t, q=q, dq=q, lam=np.ones((samples, m)), lam_d=np.ones((samples, m)),
        q1d=q[:, 1:], dq1d=q[:, 1:], tau=q, theta_hat=rng.normal(size=(samples, r)),
        e_m=q[:, 1:], s=q[:, 1:], e_f=np.zeros((samples, 1)), phi=np.zeros((samples, 1)),
        meta={"partition": {"q1": list(range(1, 7)), "q2": [0]},
              "robot": {"parameter_names": names},
              "records": records("seven", [5.0] * r, n1=6, names=names)},
    )  # fmt: skip


def test_estimates_are_grouped_by_body_with_the_parameter_names_and_units():
    log = _panda_like_log()
    fig = plots.figure_estimates(RunSeries.from_log(log))
    axes = _axes(fig)
    assert [ax.get_title(loc="left") for ax in axes] == [f"body of j{b}" for b in (1, 2, 3)]
    first = axes[0]
    labels = [t.get_text() for t in first.get_legend().get_texts()]
    assert labels[:4] == ["m (kg)", "mcx (kg·m)", "Izz (kg·m²)", "fv (N·m·s/rad)"]
    solid = [ln for ln in first.lines if ln.get_linestyle() == "-"]
    for line, column in zip(solid, (0, 1, 2, 9), strict=True):  # j1's m, mcx, Izz and fv
        np.testing.assert_array_equal(line.get_ydata(), log.theta_hat[:, column])


def test_parameter_groups_without_bodies():
    assert plots.parameter_groups([f"theta{i}" for i in range(1, 4)]) == [
        ("θ̂1", [0]), ("θ̂2", [1]), ("θ̂3", [2]),
    ]  # fmt: skip
    groups = plots.parameter_groups([f"p{i}" for i in range(14)])
    assert [idx for _, idx in groups] == [list(range(6)), list(range(6, 12)), [12, 13]]


def _boxes(fig: Figure):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    axes = [ax.get_window_extent(renderer) for ax in _axes(fig)]
    legends = [leg.get_window_extent(renderer) for leg in fig.legends]
    legends += [ax.get_legend().get_window_extent(renderer) for ax in _axes(fig)
                if ax.get_legend() is not None]  # fmt: skip
    titles = [ax.title.get_window_extent(renderer) for ax in _axes(fig) if ax.get_title("left")]
    titles += [ax._left_title.get_window_extent(renderer) for ax in _axes(fig)]
    return axes, legends, titles, fig._suptitle.get_window_extent(renderer)


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 - 1 and b.x0 < a.x1 - 1 and a.y0 < b.y1 - 1 and b.y0 < a.y1 - 1


@pytest.mark.parametrize("log", [synthetic_log(), _panda_like_log()], ids=["n=2", "n=7"])
def test_no_legend_covers_data_and_no_title_overlaps(log):
    run = RunSeries.from_log(log)
    figures = {**{k: f(run) for k, f in plots._RUN_FIGURES.items()}, **plots._paper_figures(run)}
    for name, fig in figures.items():
        axes, legends, titles, suptitle = _boxes(fig)
        for box in (*legends, *titles, suptitle):
            assert not any(_overlap(box, ax) for ax in axes), name
        for a, b in ((x, y) for i, x in enumerate(titles) for y in titles[i + 1 :]):
            assert not _overlap(a, b), name
        assert not any(_overlap(suptitle, box) for box in (*legends, *titles)), name


@pytest.mark.parametrize("fmt, magic", [("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_figures_in_svg_and_pdf(tmp_path, fmt, magic):
    written = plot_run(synthetic_log(), tmp_path, format=fmt)
    assert [p.name for p in written] == [f"{n}.{fmt}" for n in RUN_PLOTS]
    assert all(p.read_bytes().startswith(magic) for p in written)


def test_dpi_sets_the_png_size(tmp_path):
    import struct

    (small,) = plot_run(synthetic_log(), tmp_path / "a", dpi=50)[-1:]
    (large,) = plot_run(synthetic_log(), tmp_path / "b", dpi=200)[-1:]
    size = [struct.unpack(">II", p.read_bytes()[16:24]) for p in (small, large)]
    assert size[1][0] == pytest.approx(4 * size[0][0], abs=2)


def test_an_unknown_format_is_refused(tmp_path):
    with pytest.raises(LogError, match="png, svg, pdf"):
        plot_run(synthetic_log(), tmp_path, format="jpg")


def test_prismatic_joints_are_labelled_in_metres_and_newtons():
    log = synthetic_log(meta={"joint_types": ["prismatic", "revolute"]})
    run = RunSeries.from_log(log)
    pos, vel = _axes(plots.figure_tracking(run))
    assert pos.get_ylabel() == "position (m)" and vel.get_ylabel() == "velocity (m/s)"
    assert [ax.get_ylabel() for ax in _axes(plots.figure_torques(run))] == [
        "torque (N)",
        "torque (N·m)",
    ]


# --- files ---------------------------------------------------------------------------------


def test_plot_run_writes_every_png_and_leaves_no_temporary_file(tmp_path):
    written = plot_run(synthetic_log(), tmp_path)
    assert [p.name for p in written] == [f"{n}.png" for n in RUN_PLOTS]
    for p in written:
        assert p.read_bytes()[:8] == PNG_MAGIC and p.stat().st_size > 5000
    assert sorted(os.listdir(tmp_path)) == sorted(p.name for p in written)
    assert {stat.S_IMODE(p.stat().st_mode) for p in written} == {file_mode()}


def test_paper_figures_are_figs_2_to_6(tmp_path):
    log = synthetic_log()
    written = paper_figures(log, tmp_path)
    assert [p.name for p in written] == [f"{n}.png" for n in PAPER_FIGURES]
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in written)


def test_a_failed_save_keeps_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "tracking.png"
    target.write_bytes(b"old")
    fig = plots.figure_tracking(RunSeries.from_log(synthetic_log()))

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(fig, "savefig", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        save_figure(fig, target)
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["tracking.png"]


# --- bad input -----------------------------------------------------------------------------


def _without(log: Log, name: str) -> dict:
    data = {k: getattr(log, k) for k in plots.REQUIRED_SIGNALS}
    data["meta"] = log.meta
    del data[name]
    return data


def test_a_missing_signal_is_named():
    with pytest.raises(LogError, match="'tau'"):
        RunSeries.from_log(_without(synthetic_log(), "tau"))


def test_a_truncated_signal_is_refused():
    log = synthetic_log()
    data = _without(log, "lam")
    data["lam"] = log.lam[:-5]
    with pytest.raises(LogError, match="'lam' has 196 samples but 't' has 201"):
        RunSeries.from_log(data)


def test_a_signal_of_the_wrong_width_is_refused():
    log = synthetic_log()
    data = _without(log, "lam_d")
    data["lam_d"] = np.zeros((len(log.t), 2))
    with pytest.raises(LogError, match="'lam_d' has 2 columns, expected 1"):
        RunSeries.from_log(data)


def test_time_must_increase():
    log = synthetic_log()
    data = _without(log, "t")
    data["t"] = log.t[::-1].copy()
    with pytest.raises(LogError, match="strictly increasing"):
        RunSeries.from_log(data)


def test_a_log_without_partition_is_refused():
    log = synthetic_log()
    log.meta.pop("partition")
    with pytest.raises(LogError, match="partition"):
        RunSeries.from_log(log)


def test_a_log_from_another_robot_is_refused():
    from holoforce.robot import Robot

    panda = Robot.load("panda")
    with pytest.raises(LogError, match="nq = 7"):
        RunSeries.from_log(synthetic_log(), robot=panda)


# --- the CLI and the hook ------------------------------------------------------------------


def test_plot_cli_redraws_the_plots_of_a_saved_log(tmp_path, capsys):
    log = synthetic_log(meta={"records": records("paper_two_link", BOUNDS)})
    path = log.save(tmp_path / "run" / "log.npz")
    out = tmp_path / "figs"
    assert main(["plot", str(path), "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {f"{n}.png" for n in (*RUN_PLOTS, *PAPER_FIGURES)}
    assert str(out / "tracking.png") in capsys.readouterr().out


def test_plot_cli_reports_a_missing_log(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "nope.npz")]) == 2
    assert "log file not found" in capsys.readouterr().err


def test_plot_cli_reports_a_truncated_log(tmp_path, capsys):
    path = synthetic_log().save(tmp_path / "log.npz")
    path.write_bytes(path.read_bytes()[:300])
    assert main(["plot", str(path)]) == 2
    assert "truncated" in capsys.readouterr().err


def test_run_hook_writes_plots_and_no_html_when_told(tmp_path):
    written = write_run_outputs(synthetic_log(), tmp_path, html=False)
    assert {p.name for p in written} == {f"{n}.png" for n in RUN_PLOTS}


def test_paper_runs_are_recognised_by_their_records_name():
    assert is_paper_run(synthetic_log(meta={"records": records("paper_two_link")}))
    assert not is_paper_run(synthetic_log(meta={"records": records("panda_plane")}))
    assert not is_paper_run(synthetic_log(meta={"records": None}))  # no records: no name


def _dashed_levels(ax) -> list[float]:
    return sorted(float(ln.get_ydata()[0]) for ln in ax.lines if ln.get_linestyle() == "--")


@pytest.mark.parametrize(
    ("projection", "extra"), [("pomet_praly", 0.1), ("simplified", 0.0), ("none", None)]
)
def test_estimates_draw_the_bound_the_projection_enforces(projection, extra):
    """(11) keeps |θ̂_i| < M_i + ε: the dashed lines are there, not at ±M_i."""
    r = len(BOUNDS)
    law = LawRecord.resolve(
        "paper", {"M": BOUNDS, "epsilon": 0.1}, {"projection": projection}, (1, 1, r), np.zeros(r)
    )
    log = synthetic_log(meta={"records": RunRecords(name="synthetic", law=law).to_table()})
    fig = plots.figure_estimates(RunSeries.from_log(log))
    for i, ax in enumerate(_axes(fig)):
        if extra is None:
            assert _dashed_levels(ax) == []
        else:
            bound = BOUNDS[i] + extra
            assert _dashed_levels(ax) == pytest.approx([-bound, bound])
    labels = fig_labels(fig)
    if projection == "pomet_praly":
        assert any("M_i + ε" in label for label in labels), labels


def test_grouped_estimates_have_distinct_colours_and_bounds_in_their_colour():
    """Eleven estimates in one panel: eleven colours, each bound dashed in its estimate's."""
    from matplotlib.colors import to_rgba

    rng = np.random.default_rng(2)
    names = [f"j1.p{k}" for k in range(11)]
    log = _panda_like_log()
    r = len(names)
    log = Log(
        **{k: getattr(log, k) for k in ("t", "q", "dq", "lam", "lam_d", "q1d", "dq1d", "tau",
                                          "e_m", "s", "e_f", "phi")},
        theta_hat=rng.normal(size=(len(log.t), r)),
        meta={**log.meta, "records": records("seven", list(range(1, 12)), n1=6, names=names)},
    )  # fmt: skip
    (ax,) = _axes(plots.figure_estimates(RunSeries.from_log(log)))
    solid = [ln for ln in ax.lines if ln.get_linestyle() == "-"]
    dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--" and len(ln.get_ydata())]
    colours = [to_rgba(ln.get_color()) for ln in solid]
    assert len(solid) == 11 and len(set(colours)) == 11
    for k in range(len(solid)):
        bound = (k + 1) + 0.5  # M_k + ε, the default ε of (11)
        mine = [d for d in dashed if abs(abs(float(d.get_ydata()[0])) - bound) < 1e-12]
        assert len(mine) == 2 and all(to_rgba(d.get_color()) == colours[k] for d in mine)


def test_the_force_legend_has_no_contact_lost_without_a_lift_off():
    """A MuJoCo run that starts just off the surface and then stays in contact: no lift-off,
    no "contact lost" entry; one that lifts off later gets it."""
    steady = synthetic_log()
    contact = np.ones(len(steady.t))
    contact[:3] = 0.0  # the first steps before the first touch
    steady.extra["contact"] = contact[:, None]
    fig = plots.figure_force(RunSeries.from_log(steady))
    assert "contact lost" not in fig_labels(fig)
    lifted = synthetic_log()
    contact = contact.copy()
    contact[100:110] = 0.0
    lifted.extra["contact"] = contact[:, None]
    assert "contact lost" in fig_labels(plots.figure_force(RunSeries.from_log(lifted)))
