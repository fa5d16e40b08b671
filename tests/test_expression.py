"""kind = "expression": φ written by the user, A, ∂φ/∂t, Ȧ and the drift derived exactly.

Checked numerically: A against central differences of φ(q), ∂φ/∂t against differences in t,
Ȧ against differences of A along the motion, the drift against differences of φ̇ along a
trajectory, A J = 0 at random states; against the built-in sphere (round-off) and the
hand-derived ellipse (A to 1e-12, drift to 1e-10); the table protocol's checks.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import sympy
from expression_cases import general_expression

from holoforce.constraints import build_constraint, check_definition, codegen, load_constraint
from holoforce.constraints.expression import ExpressionConstraint
from holoforce.exceptions import ConstraintDefinitionError, ConstraintError, ScenarioError
from holoforce.robot import Configuration, Robot

ROOT = Path(__file__).resolve().parents[1]
HAND_ELLIPSE = ROOT / "examples" / "paper_ellipse.py"  # the ellipse derived by hand

SPHERE = {
    "kind": "expression",
    "frame": "tool0",
    "partition": ["shoulder_lift_joint"],
    "reference_q": [0.0, -1.57, 1.57, -1.57, -1.57, 0.0],
    "phi": ["sqrt((p[0] - cx)**2 + (p[1] - cy)**2 + (p[2] - cz)**2) - r"],
    "nominal": {"cx": 0.48717, "cy": 0.10922, "cz": 0.18178, "r": 0.25},
    "true": {"cx": 0.49217, "cz": 0.17678, "r": 0.255},
}


@pytest.fixture(scope="module")
def ur5():
    return Robot.load("ur5")


@pytest.fixture(scope="module")
def paper():
    return Robot.load("paper_two_link")


@pytest.fixture(scope="module")
def general(ur5):
    """Two rows using p, another frame b, q and t (a moving, joint-coupled constraint)."""
    return general_expression(ur5)


def _random_states(n, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-2, 2, n), rng.normal(size=n), rng.normal(size=n), rng.uniform(0, 2)


def _values(c, q, dq, t):
    return c.evaluate(Configuration(c.robot, q, dq), t)


# --- the derivatives against finite differences ------------------------------------------------


@pytest.mark.parametrize("which", ["sphere", "general"])
def test_jacobian_and_time_derivative_match_central_differences(which, general, ur5):
    c = general if which == "general" else build_constraint(SPHERE, ur5).nominal
    h = 1e-6
    for q, dq, _, t in _random_states(c.n, 5, 1):
        v = _values(c, q, dq, t)
        fd = np.column_stack(
            [(c.value(q + h * e, t) - c.value(q - h * e, t)) / (2 * h) for e in np.eye(c.n)]
        )
        np.testing.assert_allclose(v.A, fd, atol=1e-8)
        fd_t = (c.value(q, t + h) - c.value(q, t - h)) / (2 * h)
        np.testing.assert_allclose(v.phi_t, fd_t, atol=1e-8)
        np.testing.assert_allclose(v.phi, c.value(q, t), atol=0)


def test_jacobian_dot_and_drift_match_differences_along_a_trajectory(general):
    """Ȧ = d/ds A(q(s), s); drift = φ̈ − A q̈ with φ̇ = A q̇ + ∂φ/∂t along q(s) = q + s q̇ + s² q̈/2."""
    c, h = general, 1e-5
    for q, dq, ddq, t in _random_states(c.n, 5, 2):
        v = _values(c, q, dq, t)

        def phi_dot(s, q=q, dq=dq, ddq=ddq, t=t):
            qs, dqs = q + s * dq + 0.5 * s * s * ddq, dq + s * ddq
            w = _values(c, qs, dqs, t + s)
            return w.A @ dqs + w.phi_t

        # Ȧ = ∂A/∂q·q̇ + ∂A/∂t: differences of A along (q̇, 1)
        A_lin_p = _values(c, q + h * dq, dq, t + h).A
        A_lin_m = _values(c, q - h * dq, dq, t - h).A
        np.testing.assert_allclose(v.A_dot, (A_lin_p - A_lin_m) / (2 * h), atol=1e-7)
        phi_ddot = (phi_dot(h) - phi_dot(-h)) / (2 * h)
        np.testing.assert_allclose(v.drift, phi_ddot - v.A @ ddq, atol=1e-7)


def test_velocity_map_annihilates_A_and_psi_lands_on_the_constraint(general):
    c = general
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = c.project(rng.uniform(-1, 1, c.n), 0.2)
        dq = rng.normal(size=c.n)
        s = c.state(q, dq, 0.2)
        np.testing.assert_allclose(s.A @ s.J, 0.0, atol=1e-12)
        np.testing.assert_allclose(c.value(q, 0.2), 0.0, atol=1e-11)


# --- against independent implementations --------------------------------------------------------


def test_the_sphere_as_an_expression_is_the_built_in_sphere_to_round_off(ur5):
    built_in = load_constraint("ur5_sphere", ur5)
    expr = build_constraint(SPHERE, ur5)
    for a, b in ((built_in.nominal, expr.nominal), (built_in.true, expr.true)):
        for q, dq, _, t in _random_states(6, 4, 4):
            va, vb = _values(a, q, dq, t), _values(b, q, dq, t)
            for key in ("phi", "A", "phi_t", "A_dot", "drift"):
                np.testing.assert_allclose(getattr(vb, key), getattr(va, key), atol=1e-14)


def _hand_ellipse():
    spec = importlib.util.spec_from_file_location("hand_ellipse", HAND_ELLIPSE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ellipse


ELLIPSE_PHI = "sqrt(a*b) * (sqrt((p[0] - cx)**2/a**2 + (p[2] - cz)**2/b**2) - 1)"


def test_the_ellipse_matches_the_hand_derived_one(paper):
    """A to 1e-12, the drift to 1e-10 against the page of calculus of examples/paper_ellipse.py."""
    hand = _hand_ellipse()(paper, center=(0.3, 0.2), semi_axes=(1.5, 1.2)).nominal
    expr = ExpressionConstraint(
        paper, "ee", [ELLIPSE_PHI], params={"cx": 0.3, "cz": 0.2, "a": 1.5, "b": 1.2},
        partition=["joint2"], reference_q=[0.3, 1.5],
    )  # fmt: skip
    for q, dq, _, _t in _random_states(2, 20, 5):
        vh, ve = _values(hand, q, dq, 0.0), _values(expr, q, dq, 0.0)
        np.testing.assert_allclose(ve.phi, vh.phi, atol=1e-12)
        np.testing.assert_allclose(ve.A, vh.A, atol=1e-12)
        np.testing.assert_allclose(ve.A_dot, vh.A_dot, atol=1e-10)
        np.testing.assert_allclose(ve.drift, vh.drift, atol=1e-10)


def test_the_python_route_builds_the_same_constraint(ur5):
    """φ as a function of the symbols, or as SymPy expressions, gives the string's values."""

    def phi(p, cx, cy, cz, r):
        return [sympy.sqrt((p[0] - cx) ** 2 + (p[1] - cy) ** 2 + (p[2] - cz) ** 2) - r]

    params = SPHERE["nominal"]
    kw = {"partition": SPHERE["partition"], "reference_q": SPHERE["reference_q"]}
    from_text = ExpressionConstraint(ur5, "tool0", SPHERE["phi"], params=params, **kw)
    from_fn = ExpressionConstraint(ur5, "tool0", phi, params=params, **kw)
    s = ExpressionConstraint.symbols(6, params=list(params))
    rows = phi(s["p"], s["cx"], s["cy"], s["cz"], s["r"])
    from_sympy = ExpressionConstraint(ur5, "tool0", rows, params=params, **kw)
    for q, dq, _, t in _random_states(6, 3, 6):
        ref = _values(from_text, q, dq, t)
        for c in (from_fn, from_sympy):
            v = _values(c, q, dq, t)
            np.testing.assert_array_equal(v.A, ref.A)
            np.testing.assert_array_equal(v.drift, ref.drift)


def test_the_python_backend_without_a_compiler_gives_the_same_values(general, monkeypatch):
    monkeypatch.setattr(codegen, "compiler", lambda: (None, "no C compiler found (test)"))
    c = general.perturbed(name="python backend")
    assert c.functions.backend == "python"
    assert "no C compiler" in c.functions.reason
    assert general.functions.backend == "compiled"
    for q, dq, _, t in _random_states(6, 3, 7):
        a, b = _values(general, q, dq, t), _values(c, q, dq, t)
        for key in ("phi", "A", "phi_t", "A_dot", "drift"):
            np.testing.assert_allclose(getattr(b, key), getattr(a, key), atol=1e-13)


# --- uncertainty -------------------------------------------------------------------------------


def test_true_values_override_the_nominal_and_live_on_the_plant_robot(ur5):
    plant = ur5.perturbed(link_lengths={"elbow_joint": 0.43})
    uc = build_constraint(SPHERE, ur5, true_robot=plant)
    assert uc.nominal.params["r"] == 0.25 and uc.true.params["r"] == 0.255
    assert uc.true.params["cy"] == uc.nominal.params["cy"]
    assert uc.true.robot is plant and uc.nominal.robot is ur5
    q = np.array(SPHERE["reference_q"])
    p_true = plant.frame_position(q, "tool0")
    c = np.array([0.49217, 0.10922, 0.17678])
    np.testing.assert_allclose(uc.true.value(q, 0.0), [np.linalg.norm(p_true - c) - 0.255])
    assert uc.nominal.functions.library == uc.true.functions.library  # θ is an input


def test_a_moving_surface_through_t(ur5):
    spec = {**SPHERE, "phi": ["p[2] - z0 - a*sin(w*t)"], "partition": ["shoulder_lift_joint"]}
    spec["nominal"], spec["true"] = {"z0": 0.4, "a": 0.01, "w": 2.0}, {"a": 0.02}
    uc = build_constraint(spec, ur5)
    q = np.array(SPHERE["reference_q"])
    t = 0.3
    np.testing.assert_allclose(uc.nominal.time_derivative(q, t), [-0.02 * np.cos(0.6)])
    np.testing.assert_allclose(uc.true.time_derivative(q, t), [-0.04 * np.cos(0.6)])
    v = uc.true.evaluate(Configuration(ur5, q, np.zeros(6)), t)
    np.testing.assert_allclose(v.drift, [0.02 * 4.0 * np.sin(0.6)], atol=1e-15)


# --- the table ---------------------------------------------------------------------------------


def test_a_constraint_file_of_the_kind_loads(ur5, tmp_path):
    path = tmp_path / "cyl.toml"
    path.write_text(
        'kind = "expression"\nframe = "tool0"\nphi = ["sqrt((p[0] - cx)**2 + p[1]**2) - r"]\n'
        "[nominal]\ncx = 0.3\nr = 0.3\n[true]\nr = 0.31\n"
    )
    uc = load_constraint(path, ur5)
    assert uc.meta["kind"] == "expression" and uc.true.params == {"cx": 0.3, "r": 0.31}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"phi": ["p[0] ^ 2"]}, "key 'phi[0]': refused token '^' at column 6"),
        ({"phi": ["open(p[0])"]}, "refused token 'open' at column 1"),
        ({"phi": ["r + s"]}, "refused token 's' at column 5"),
        ({"phi": "p[0]"}, "key 'phi': expected a non-empty list"),
        ({"phi": []}, "key 'phi': expected a non-empty list"),
        ({"true": {"rr": 0.3}}, "key 'true.rr': expected a parameter of [nominal]"),
        ({"nominal": {"r": "big"}}, "key 'nominal.r': expected a number"),
        ({"nominal": {"sin": 1.0}}, "key 'nominal.sin': expected a parameter name"),
        ({"frames": {"q": "wrist_1_link"}}, "key 'frames.q'"),
        ({"offset": 1.0}, "unknown key 'offset'"),
    ],
)
def test_bad_tables_name_the_key(change, message):
    spec = {**SPHERE, **change}
    with pytest.raises(ConstraintDefinitionError) as info:
        check_definition(spec, "s.toml")
    assert message in str(info.value)
    assert "s.toml" in str(info.value)


def test_robot_checks_name_the_frame_and_the_joint_index(ur5):
    with pytest.raises(ConstraintDefinitionError, match="key 'frame'"):
        build_constraint({**SPHERE, "frame": "nope"}, ur5)
    with pytest.raises(ConstraintDefinitionError, match="frames"):
        build_constraint({**SPHERE, "frames": {"b": "nope"}}, ur5)
    bad = {**SPHERE, "phi": ["q[6] - r"]}
    check_definition(bad)  # no robot: any index
    with pytest.raises(ConstraintDefinitionError, match="index of q below its size 6"):
        build_constraint(bad, ur5)


def test_a_non_finite_phi_is_refused_at_construction(ur5):
    with pytest.raises(ConstraintDefinitionError, match="not finite"):
        build_constraint({**SPHERE, "phi": ["log(p[2] - 5.0)"]}, ur5)


def test_python_route_refuses_stray_symbols(ur5):
    x = sympy.Symbol("x")
    with pytest.raises(ConstraintDefinitionError, match=r"symbols \['x'\]"):
        ExpressionConstraint(ur5, "tool0", [x + 1])


def test_surface_residual_only_for_phi_of_p(general, ur5):
    c = build_constraint(SPHERE, ur5).nominal
    h, G, _ = c._residual(np.array([0.48717, 0.10922, 0.43178]), 0.0)
    np.testing.assert_allclose(h, [0.0], atol=1e-15)
    np.testing.assert_allclose(G, [[0.0, 0.0, 1.0]], atol=1e-15)
    with pytest.raises(ConstraintError, match="not only on the contact point"):
        general._residual(np.zeros(3), 0.0)


# --- every parameter a scenario key --------------------------------------------------------------


def test_a_parameter_is_a_scenario_key_that_compiles_nothing():
    """--set constraint.true.a reaches the true ellipse; the library is the nominal's, cached."""
    import warnings

    from holoforce.scenario import load_scenario
    from holoforce.simulation import build_simulation

    scn = load_scenario("paper_ellipse", {"constraint.true.a": 1.55, "simulation.duration": 0.1})
    assert scn.get("constraint.true.a") == 1.55
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the note that q(0) is projected onto the true ellipse
        sim = build_simulation(scn)
    uc = sim.constraint
    assert uc.true.params["a"] == 1.55 and uc.nominal.params["a"] == 1.5
    assert uc.true.functions.library == uc.nominal.functions.library
    assert not uc.true.functions.compiled_now
    with pytest.raises(ScenarioError, match=r"true\.aa"):
        load_scenario("paper_ellipse", {"constraint.true.aa": 1.55})


def test_design_samples_the_expression_delta_j2(paper):
    """The bound estimation of `design` (δ = sup ‖ΔJ2‖) works on the kind like any other."""
    spec = {
        "kind": "expression", "frame": "ee", "partition": ["joint2"], "reference_q": [0.75, 1.62],
        "phi": [ELLIPSE_PHI], "nominal": {"cx": 0.3, "cz": 0.2, "a": 1.5, "b": 1.2},
    }  # fmt: skip
    exact = build_constraint(spec, paper).delta_J2_bound((0.4, 1.1), n_samples=20)
    assert exact.value == 0.0
    off = build_constraint({**spec, "true": {"a": 1.53, "cx": 0.33}}, paper)
    bound = off.delta_J2_bound((0.4, 1.1), n_samples=20)
    assert 0.0 < bound.value < 1.0 and bound.n_failed == 0
