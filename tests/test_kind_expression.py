"""cpp/kinds/expression.hpp: the compiled core's expression kind against the Python path.

The core's φ, A, ∂φ/∂t, Ȧ and drift of an expression constraint (the generated C called through
function pointers, the chain rule in C++) equal the Python path's at random states; the sphere
of ur5_sphere written as an expression gives the built-in sphere's closed loop on the compiled
path (q within 1e-8 rad over 2 s); the expression examples run compiled.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from expression_cases import general_expression

from holoforce.compiled import core_module
from holoforce.constraints import build_constraint
from holoforce.constraints.compiled import constraint_unsupported, core_constraint
from holoforce.resources import data_dir
from holoforce.robot import Configuration, Robot
from holoforce.simulation import build_simulation
from holoforce.simulation.compiled import choose_backend

core, REASON = core_module()
pytestmark = pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {REASON}")

#: Whether this core has the expression kind (cpp/kinds/expression.hpp); without it the kind is
#: refused by name and runs on Python (test_a_core_without_the_kind_refuses_it_by_name).
HAS_KIND = core is not None and "expression" in getattr(core, "KINDS", {})
needs_kind = pytest.mark.skipif(
    not HAS_KIND, reason="this compiled core has no expression kind (it is refused by name)"
)

EXAMPLES = data_dir("examples")

#: ur5_sphere's sphere (constraints/ur5_sphere.toml) as an expression, with the example's
#: partition override.
SPHERE_TABLE = """[constraint]
kind = "expression"
frame = "tool0"
partition = ["elbow_joint"]
reference_q = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]
phi = ["sqrt((p[0] - cx)**2 + (p[1] - cy)**2 + (p[2] - cz)**2) - r"]
[constraint.nominal]
cx = 0.48717
cy = 0.10922
cz = 0.18178
r = 0.25
[constraint.true]
cx = 0.49217
cz = 0.17678
r = 0.255

"""


@pytest.fixture(scope="module")
def ur5():
    return Robot.load("ur5")


@needs_kind
@pytest.mark.parametrize("which", ["general", "sphere"])
def test_the_core_evaluates_what_python_does(which, ur5):
    c = (
        general_expression(ur5, "expression")
        if which == "general"
        else build_constraint({**_sphere_dict(), "partition": ["shoulder_lift_joint"]}, ur5).true
    )
    assert constraint_unsupported(c, "nominal") is None
    cc = core_constraint(core, c)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, dq, t = rng.uniform(-2, 2, 6), rng.normal(size=6), float(rng.uniform(0, 2))
        py = c.evaluate(Configuration(ur5, q, dq), t)
        cpp = cc.evaluate(q, dq, t)
        for key in ("phi", "A", "phi_t", "A_dot", "drift"):
            np.testing.assert_allclose(cpp[key], getattr(py, key), rtol=0, atol=1e-13)
        phi, A, phi_t = cc.residual(q, t)
        ref = c.residual(q, t)
        for got, want in zip((phi, A, phi_t), ref, strict=True):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)


def _sphere_dict():
    return {
        "kind": "expression",
        "frame": "tool0",
        "reference_q": [0.0, -1.57, 1.57, -1.57, -1.57, 0.0],
        "phi": ["sqrt((p[0] - cx)**2 + (p[1] - cy)**2 + (p[2] - cz)**2) - r"],
        "nominal": {"cx": 0.48717, "cy": 0.10922, "cz": 0.18178, "r": 0.25},
        "true": {"cx": 0.49217, "cz": 0.17678, "r": 0.255},
    }


@needs_kind
def test_without_compiled_derivatives_the_run_stays_on_python(ur5, monkeypatch):
    from holoforce.constraints import codegen

    monkeypatch.setattr(codegen, "compiler", lambda: (None, "no C compiler found (test)"))
    c = general_expression(ur5, "expression")
    reason = constraint_unsupported(c, "nominal")
    assert reason.startswith("the nominal expression constraint's derivatives are not compiled")
    assert "no C compiler found (test)" in reason


def _ur5_sphere_as_expression(tmp_path):
    text = (EXAMPLES / "ur5_sphere.toml").read_text()
    block = re.search(r"^\[constraint\]\n.*?(?=^\[plant\])", text, re.M | re.S).group(0)
    path = tmp_path / "ur5_sphere_expression.toml"
    path.write_text(text.replace(block, SPHERE_TABLE))
    return path


#: A joint-space q1d for both runs: the example's task-space path is made by each kind's own
#: chart (the sphere's exponential map, the expression's projection along the normal), two
#: different paths on the same sphere.
Q1D = {
    "kind": "sinusoid",
    "offset": [0.0, -1.57, -1.57, -1.57, 0.0],
    "amplitude": [0.1, 0.05, 0.1, 0.1, 0.1],
    "omega": 1.5,
}


@needs_kind
def test_the_sphere_as_an_expression_gives_the_built_in_closed_loop(tmp_path):
    """ur5_sphere on the compiled path, built-in sphere vs expression: q within 1e-8 over 2 s."""
    overrides = {"simulation.duration": 2.0, "simulation.backend": "compiled", "desired.q1": Q1D}
    logs = []
    for path in (EXAMPLES / "ur5_sphere.toml", _ur5_sphere_as_expression(tmp_path)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sim = build_simulation(path, overrides=overrides)
        assert choose_backend(sim).name == "compiled"
        logs.append(sim.run())
    built_in, expression = logs
    assert built_in.t[-1] == pytest.approx(2.0)
    np.testing.assert_allclose(expression.q, built_in.q, rtol=0, atol=1e-8)
    np.testing.assert_allclose(expression.lam, built_in.lam, rtol=0, atol=1e-5)


@needs_kind
@pytest.mark.parametrize("name", ["paper_ellipse", "paper_joint_space"])
def test_expression_examples_agree_on_both_paths(name):
    runs = {}
    for backend in ("python", "compiled"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sim = build_simulation(
                name, overrides={"simulation.duration": 0.2, "simulation.backend": backend}
            )
        runs[backend] = sim.run()
    np.testing.assert_allclose(runs["compiled"].q, runs["python"].q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(runs["compiled"].lam, runs["python"].lam, rtol=0, atol=1e-7)


@pytest.mark.skipif(HAS_KIND, reason="this core has the expression kind")
def test_a_core_without_the_kind_refuses_it_by_name(ur5):
    """The expression kind runs on Python; ``auto`` says the core lacks it, by the kind's name."""
    c = general_expression(ur5, "expression")
    assert "the nominal constraint kind ExpressionConstraint" in constraint_unsupported(
        c, "nominal"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation("paper_ellipse", overrides={"simulation.duration": 0.01})
    backend = choose_backend(sim)
    assert backend.name == "python"
    assert "constraint kind ExpressionConstraint" in backend.reason


@needs_kind
@pytest.mark.parametrize("name", ["paper_ellipse", "panda_cylinder"])
def test_the_plants_surface_friction_follows_the_expressions_normal(name):
    """The core's external forces and KKT solve against the Python plant near the true surface,
    for a tangent-following wall friction whose normal N = A J_p⁺ varies: the core's SVD of
    J_pᵀ itself (the paper arm, n = 2) or of R from its QR (the Panda, n = 7) against LAPACK's
    dgelss, to 1e-12 of each quantity's size."""
    from holoforce.simulation.compiled import core_plant

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(name, overrides={"simulation.duration": 0.01})
    plant = sim.plant
    assert plant.tangential_friction.normal is None  # N follows the surface
    p = core_plant(core, plant)
    c = plant.constraint
    rng = np.random.default_rng(5)
    for t in (0.0, 0.7):
        for _ in range(3):
            q1 = c.reference_q[c.partition.q1] + 0.05 * rng.standard_normal(c.n - c.m)
            q = c.on_manifold(q1, t, q2_guess=c.reference_q[c.partition.q2])
            q, dq = q + 1e-3 * rng.standard_normal(c.n), rng.standard_normal(c.n)
            config = Configuration(plant.robot, q, dq)
            A = c.jacobian(q, t)
            tau = rng.standard_normal(c.n)
            want, sol = plant.external_forces(config, A, t), plant.solve(t, q, dq, tau)
            got, (ddq, lam, _) = p.external_forces(q, dq, t), p.solve(t, q, dq, tau)
            for a, b in ((got, want), (ddq, sol.ddq), (lam, sol.lam)):
                scale = max(1.0, float(np.max(np.abs(b))))
                assert np.max(np.abs(np.asarray(a) - b)) <= 1e-12 * scale, (a, b)


@needs_kind
@pytest.mark.parametrize("q2", [0.0, np.pi])
def test_the_surface_frictions_normal_at_a_stretched_or_folded_arm(q2):
    """The paper arm stretched (q2 = 0) or folded (q2 = π): J_p has rank 1, so the core's one
    normal comes from the SVD with dgelss's cut (not the full-rank QR), and its external forces
    still equal the Python plant's to 1e-12 of their size; one state off the singular set takes
    the QR, to the same tolerance. There ṗ lies in the span of the one normal, so the sliding
    velocity w = ṗ − N₀(N₀ᵀṗ)/‖N₀‖² is round-off: a Coulomb band of 1 mm/s keeps the friction
    continuous in it (without one, w/‖w‖ is round-off's direction)."""
    from holoforce.simulation.compiled import core_plant

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation("paper_ellipse", overrides={"simulation.duration": 0.01})
    plant, tf = sim.plant, sim.plant.tangential_friction
    assert tf.normal is None and tf.direction == "tangent"
    tf.coulomb_band = 1e-3
    p = core_plant(core, plant)
    rng = np.random.default_rng(8)
    for q, t in (([0.6, q2], 0.0), ([1.1, q2], 0.3), ([0.75, q2 + 0.4], 0.1)):
        q, dq = np.array(q), rng.standard_normal(2)
        config = Configuration(plant.robot, q, dq)
        J = tf.point_jacobian(config)
        rank = np.linalg.matrix_rank(J, tol=1e-12 * np.linalg.norm(J, 2))
        assert rank == (2 if q[1] != q2 else 1)
        want = plant.external_forces(config, plant.constraint.jacobian(q, t), t)
        got = p.external_forces(q, dq, t)
        scale = max(1.0, float(np.max(np.abs(want))))
        assert np.max(np.abs(np.asarray(got) - want)) <= 1e-12 * scale, (got, want)
