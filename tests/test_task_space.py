"""Task-space paths → q1d(t): phase law, shapes, charts, IK, the spline and its checks."""

import math
import warnings

import numpy as np
import pytest

from holoforce.constraints import load_constraint
from holoforce.exceptions import ScenarioError, TrajectoryError
from holoforce.reference.task_space import (
    Circle,
    FigureEight,
    PhaseLaw,
    PointKinematics,
    Segment,
    TaskSpacePath,
    TaskSpaceTrajectory,
    partition_conditioning,
    solve_point_ik,
    surface_chart,
    task_space_from_spec,
    task_space_q1d,
)


@pytest.fixture(scope="module")
def plane(panda):
    return load_constraint("panda_tilted_moving_plane", panda).nominal


@pytest.fixture(scope="module")
def line(panda):
    return load_constraint("panda_line", panda).nominal


@pytest.fixture(scope="module")
def sphere(ur5):
    return load_constraint("ur5_sphere", ur5).nominal


def _center(c):
    return PointKinematics(c)(c.reference_q)[0]


def _path(c, shape, period=2.0, ramp=0.5, axis=None):
    return TaskSpacePath(surface_chart(c, _center(c), axis), shape, PhaseLaw(period, ramp))


@pytest.fixture(scope="module")
def eight(plane):
    return task_space_q1d(plane, _path(plane, FigureEight(0.2, 0.1)), 2.0)


# --- phase law and shapes ----------------------------------------------------------------------


def test_phase_law_starts_at_rest_and_is_c2():
    law = PhaseLaw(period=2.0, ramp=0.8, phase=0.3)
    assert law(0.0) == (0.3, 0.0, 0.0)
    h = 1e-6
    for t in [0.1, 0.4, 0.79, 0.8, 1.3, 3.0]:
        _, da, dda = law(t)
        assert (law(t + h)[0] - law(t - h)[0]) / (2 * h) == pytest.approx(da, abs=1e-7)
        assert (law(t + h)[1] - law(t - h)[1]) / (2 * h) == pytest.approx(dda, abs=1e-5)
    # continuity of α, α̇, α̈ across the end of the ramp, then full speed 2π/period
    below, above = law(0.8 - 1e-9), law(0.8 + 1e-9)
    assert np.allclose(below, above, atol=1e-6)
    assert law(2.0)[1] == pytest.approx(math.pi)
    assert law(2.0)[0] == pytest.approx(0.3 + math.pi * (2.0 - 0.4))


def test_phase_law_rejects_bad_values():
    with pytest.raises(TrajectoryError, match="period"):
        PhaseLaw(0.0)
    with pytest.raises(TrajectoryError, match="ramp"):
        PhaseLaw(1.0, ramp=-1.0)


def test_shapes():
    alphas = np.linspace(0, 2 * math.pi, 50)
    circle = Circle(0.1)
    assert np.allclose([np.linalg.norm(circle.point(a)) for a in alphas], 0.1)
    eight = FigureEight(0.2, 0.1)
    pts = np.array([eight.point(a) for a in alphas])
    assert np.allclose(eight.point(0.0), 0.0)
    assert pts[:, 0].max() == pytest.approx(0.1, rel=1e-3)
    assert pts[:, 1].max() == pytest.approx(0.05, rel=1e-2)
    seg = Segment(0.3)
    assert not seg.planar
    assert all(seg.point(a)[1] == 0.0 for a in alphas)
    with pytest.raises(TrajectoryError, match="radius"):
        Circle(-1.0)


# --- charts ------------------------------------------------------------------------------------


def test_plane_chart_follows_the_moving_nominal_plane(plane):
    chart = surface_chart(plane, _center(plane) + 0.05 * plane.normal)  # projected back
    for t in [0.0, 1.0, 2.5]:
        for xy in ([0.0, 0.0], [0.1, -0.03]):
            p = chart.to_world(np.array(xy), t)
            assert plane.normal @ p == pytest.approx(plane.plane_offset(t), abs=1e-12)
    d = chart.to_world(np.array([0.1, 0.0]), 0.0) - chart.to_world(np.zeros(2), 0.0)
    assert np.linalg.norm(d) == pytest.approx(0.1)
    assert abs(d @ plane.normal) < 1e-12


def test_sphere_chart_is_the_exponential_map(sphere):
    chart = surface_chart(sphere, _center(sphere))
    c, R = sphere.sphere_center(0.0), sphere.radius
    pole = chart.to_world(np.zeros(2), 0.0) - c
    for a in np.linspace(0, 2 * math.pi, 7):
        p = chart.to_world(Circle(0.08).point(a), 0.0)
        assert np.linalg.norm(p - c) == pytest.approx(R, abs=1e-12)
        angle = math.acos(np.clip((p - c) @ pole / R**2, -1, 1))
        assert angle * R == pytest.approx(0.08, abs=1e-12)  # geodesic radius


def test_line_chart_and_planar_shapes_are_refused(line):
    chart = surface_chart(line, _center(line))
    p = chart.to_world(np.array([0.07, 0.0]), 0.0)
    phi, _, _ = line.residual(line.reference_q, 0.0)  # the reference contact is on the line
    assert np.allclose(phi, 0.0, atol=1e-4)
    assert np.allclose(line.normals.T @ (p - line.line_point(0.0)), 0.0, atol=1e-12)
    with pytest.raises(TrajectoryError, match="segment"):
        TaskSpacePath(chart, Circle(0.05), PhaseLaw(1.0))


# --- inverse kinematics ------------------------------------------------------------------------


def test_point_ik_reaches_the_target_nearest_the_rest_posture(plane):
    kin = PointKinematics(plane)
    rest = plane.reference_q
    target = kin(rest)[0] + np.array([0.05, -0.04, 0.02])
    q = solve_point_ik(kin, target, rest, rest)
    p, Jp = kin(q)
    assert np.linalg.norm(p - target) < 1e-11
    null = (np.eye(7) - np.linalg.pinv(Jp) @ Jp) @ (rest - q)
    assert np.linalg.norm(null) < 1e-9  # stationary for ½‖q − q_r‖² on p(q) = target
    assert np.allclose(solve_point_ik(kin, kin(rest)[0], rest, rest), rest, atol=1e-12)


def test_point_ik_jacobian_is_the_contact_point_jacobian(plane):
    kin = PointKinematics(plane)
    q = plane.reference_q + 0.1
    _, Jp = kin(q)
    h = 1e-6
    fd = np.column_stack([(kin(q + h * e)[0] - kin(q - h * e)[0]) / (2 * h) for e in np.eye(7)])
    assert np.allclose(Jp, fd, atol=1e-8)


def test_point_ik_out_of_reach(plane):
    kin = PointKinematics(plane)
    with pytest.raises(TrajectoryError, match="did not converge"):
        solve_point_ik(kin, np.array([3.0, 0.0, 0.5]), plane.reference_q, plane.reference_q)


# --- the q1d signal ----------------------------------------------------------------------------


def test_q1d_moves_the_contact_point_along_the_path_on_the_nominal_plane(plane, eight):
    assert isinstance(eight, TaskSpaceTrajectory)
    assert eight.size == 6
    rep = eight.report
    assert rep.max_path_error < 1e-6 and rep.max_phi < 1e-9
    assert rep.min_limit_margin > 0.1 and rep.worst_a2_ratio > 0.5
    kin = PointKinematics(plane)
    part = plane.partition
    rng = np.random.default_rng(1)
    for t in np.concatenate([[0.0, eight.t_end], rng.uniform(0, 2.0, 5)]):
        t = float(t)
        q1, dq1, _ = eight(t)
        q = part.join(q1, plane.psi(q1, t))
        p, Jp = kin(q)
        assert np.linalg.norm(p - eight.path.position(t)) < 1e-6
        st = plane.state(q, None, t)  # q̇ = J* q̇1d + v* on the nominal constraint
        h = 1e-5
        dp = (eight.path.position(t + h) - eight.path.position(max(t - h, 0.0))) / (
            t + h - max(t - h, 0.0)
        )
        assert np.allclose(Jp @ (st.J @ dq1 + st.v), dp, atol=2e-4 if t == 0.0 else 1e-5)


def test_q1d_derivatives_are_the_splines(eight):
    h = 1e-6
    for t in [0.013, 0.5, 1.27, 1.99]:
        x, dx, ddx = eight(t)
        assert np.allclose(x, eight.spline.value(t))
        assert np.allclose((eight.value(t + h) - eight.value(t - h)) / (2 * h), dx, atol=1e-7)
        assert np.allclose((eight.first(t + h) - eight.first(t - h)) / (2 * h), ddx, atol=1e-5)


def test_q1d_starts_from_the_rest_of_the_surface(plane, eight):
    # the path starts at rest, so q̇1d(0) is what the moving plane alone asks for
    kin = PointKinematics(plane)
    q1, dq1, _ = eight(0.0)
    q = plane.partition.join(q1, plane.psi(q1, 0.0))
    st = plane.state(q, None, 0.0)
    v = kin(q)[1] @ (st.J @ dq1 + st.v)
    ddot = plane.plane_offset(1e-6) - plane.plane_offset(-1e-6)
    assert np.allclose(v, ddot / 2e-6 * plane.normal, atol=1e-5)


def test_q1d_outside_its_span(eight):
    with pytest.raises(TrajectoryError, match="built for t in"):
        eight(eight.t_end + 1.0)
    with pytest.raises(TrajectoryError, match="built for t in"):
        eight.value(-0.1)


def test_joint_limits_are_checked(plane):
    with pytest.raises(TrajectoryError, match=r"joint limits .* joint 'panda_joint"):
        task_space_q1d(plane, _path(plane, Circle(0.05)), 0.5, limit_margin=1.0)


def test_unreachable_path(plane):
    with pytest.raises(TrajectoryError, match=r"t = .* s: inverse kinematics"):
        task_space_q1d(plane, _path(plane, Circle(1.5)), 0.5)


def test_a_spline_too_coarse_for_the_path_is_refused(plane):
    with pytest.raises(TrajectoryError, match="raise sample_rate"):
        task_space_q1d(plane, _path(plane, Circle(0.1), period=1.0), 1.0, sample_rate=2.0)


def test_line_segment_and_sphere_circle(line, sphere):
    seg = task_space_q1d(line, _path(line, Segment(0.2)), 1.0)
    assert seg.size == 5 and seg.report.max_path_error < 1e-6
    circle = task_space_q1d(sphere, _path(sphere, Circle(0.08)), 1.0)
    assert circle.size == 5 and circle.report.max_path_error < 1e-6


def test_building_resets_the_constraints_warm_start(plane):
    plane.psi(plane.reference_q[plane.partition.q1] + 0.3, 0.0)  # a warm start far away
    task_space_q1d(plane, _path(plane, Circle(0.03)), 0.3)
    assert plane._q2_last is None and plane._tangent is None


# --- partition ---------------------------------------------------------------------------------


def test_partition_conditioning_ranks_the_single_joints(plane, eight):
    ranking = partition_conditioning(plane, eight.q[::10], eight.times[::10])
    assert ranking[0][0] == ("panda_joint4",)
    values = [v for _, v in ranking]
    assert values == sorted(values, reverse=True)
    A = plane.residual(eight.q[0], 0.0)[1]
    j = plane.robot.joint_names.index("panda_joint2")
    worst = min(
        abs(plane.residual(q, float(t))[1][0, j]) / np.linalg.norm(plane.residual(q, float(t))[1])
        for q, t in zip(eight.q[::10], eight.times[::10], strict=True)
    )
    assert dict(ranking)[("panda_joint2",)] == pytest.approx(worst)
    assert A.shape == (1, 7)


def test_partition_conditioning_pairs(line):
    ranking = partition_conditioning(line, [line.reference_q])
    assert len(ranking) == 21 and all(len(names) == 2 for names, _ in ranking)
    A = line.residual(line.reference_q, 0.0)[1]
    names = line.robot.joint_names
    best, value = ranking[0]
    cols = [names.index(b) for b in best]
    s = np.linalg.svd(A[:, cols], compute_uv=False)[-1] / np.linalg.norm(A, 2)
    assert value == pytest.approx(s)


# --- from a spec (scenarios) -------------------------------------------------------------------


def test_from_spec(plane):
    spec = {"kind": "task_space", "path": "circle", "radius": 0.04, "period": 2.0, "ramp": 0.5}
    traj = task_space_from_spec(spec, plane, 0.5)
    assert traj.t_end >= 0.5
    assert np.linalg.norm(traj.path.position(0.0) - _center(plane)) == pytest.approx(0.04)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"path": "circle", "radius": 0.1, "period": 1.0, "bogus": 1}, "unknown key 'bogus'"),
        ({"path": "spiral", "period": 1.0}, "key 'path'"),
        ({"path": "circle", "period": 1.0}, "missing key 'radius'"),
        ({"path": "circle", "radius": 0.1, "length": 1.0, "period": 1.0}, "'length' does not"),
        ({"path": "circle", "radius": 0.1, "period": -1.0}, "'period'"),
        ({"path": "circle", "radius": 0.1, "period": 1.0, "rest": [0.0]}, "'rest'"),
        ({"path": "circle", "radius": "big", "period": 1.0}, "'radius'"),
    ],
)
def test_spec_errors(plane, spec, match):
    with pytest.raises(TrajectoryError, match=match):
        task_space_from_spec({"kind": "task_space", **spec}, plane, 0.2)


def test_scenario_kind(tmp_path):
    from holoforce.scenario import load_scenario
    from holoforce.simulation import build_simulation

    scn = load_scenario("examples/panda_wipe_plane.toml", {"simulation.duration": 0.2})
    assert scn.get("desired.q1.kind") == "task_space"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(scn)
    assert isinstance(sim.q1d, TaskSpaceTrajectory) and sim.q1d.t_end >= 0.2
    with pytest.raises(ScenarioError, match=r"desired\.q1.*does not apply"):
        scn.with_overrides({"desired.q1.radius": 0.1})  # checked when loaded, before any build


# --- any constraint on a contact frame: the manifold chart ------------------------------------

CYLINDER = {
    "kind": "expression",
    "frame": "panda_hand_tcp",
    "partition": ["panda_joint4"],
    "reference_q": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
    "phi": ["sqrt((p[0] - cx)**2 + (p[2] - cz)**2) - r"],
    "nominal": {"cx": 0.30702, "cz": 0.28687, "r": 0.2},
}


@pytest.fixture(scope="module")
def cylinder(panda):
    from holoforce.constraints import build_constraint

    return build_constraint(CYLINDER, panda).nominal


def test_manifold_chart_puts_an_expression_path_on_its_surface(cylinder):
    """Every chart point is on φ = 0 and the path's q1d keeps the contact point on it."""
    path = _path(cylinder, FigureEight(0.1, 0.06))
    for t in np.linspace(0.0, 2.0, 9):
        x = path.position(t)
        assert math.hypot(x[0] - 0.30702, x[2] - 0.28687) == pytest.approx(0.2, abs=1e-12)
    traj = task_space_q1d(cylinder, path, 1.0)
    assert traj.report.max_path_error < 1e-4 and traj.report.max_phi < 1e-10


def test_manifold_chart_of_a_custom_constraint_with_a_frame(panda):
    """A user's opaque φ(q) on a frame takes a task-space path (the chart needs no geometry)."""
    from holoforce.constraints import CustomConstraint

    q_ref = np.array(CYLINDER["reference_q"])
    z0 = panda.frame_position(q_ref, "panda_hand_tcp")[2]
    c = CustomConstraint(
        panda, 1, lambda q, t: np.array([panda.frame_position(q, "panda_hand_tcp")[2] - z0]),
        time_invariant=True, frame="panda_hand_tcp", partition=["panda_joint4"],
        reference_q=q_ref, name="opaque plane",
    )  # fmt: skip
    spec = {"kind": "task_space", "path": "circle", "radius": 0.03, "period": 2.0}
    traj = task_space_from_spec(spec, c, 0.3)
    for t in (0.0, 0.5, 1.0):
        assert traj.path.position(t)[2] == pytest.approx(z0, abs=1e-11)
    assert traj.report.max_path_error < 1e-4


def test_a_constraint_without_a_frame_is_refused_by_name(panda):
    from holoforce.constraints import JointLinearConstraint

    c = JointLinearConstraint(panda, np.eye(7)[3], value=[-2.356], name="joint4 held")
    spec = {"kind": "task_space", "path": "circle", "radius": 0.03, "period": 2.0}
    with pytest.raises(TrajectoryError, match="needs a constraint on a contact frame"):
        task_space_from_spec({**spec, "center": [0.3, 0.0, 0.5]}, c, 0.3)
