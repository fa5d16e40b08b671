"""holoforce.control.compiled: the compiled controller against the Python one it is built from.

:func:`compile_controller` gives a :class:`Controller` with the reference's API whose ``step``
is one call into the core. Held here: τ, every signal and ẋ_c of ``compute``/``derivative`` at
random states, a sequence of ``step`` calls (τ and x_c after each), both to 1e-12 of each
quantity's size (round-off of a different summation order), on the paper example and the Panda
plane, with the options and force extensions the core mirrors; bad input raises the exception
classes the Python controller raises; what the core cannot mirror is a BackendError naming why.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import holoforce.control.compiled as control_compiled
from holoforce.compiled import core_module
from holoforce.control import ComputedTorqueController, Measurement, RobustAdaptiveController
from holoforce.control.compiled import CompiledController, compile_controller, law_unsupported
from holoforce.exceptions import BackendError
from holoforce.signals import FunctionSignal
from holoforce.simulation import build_simulation

core, REASON = core_module()
needs_core = pytest.mark.skipif(core is None, reason=f"compiled core unavailable: {REASON}")

RTOL = 1e-12

#: The variants held: the examples' own law, the options and the force extensions.
VARIANTS = [
    {},
    {"controller.options.evaluate_at": "nominal_manifold"},
    {"controller.options.evaluate_at": "nominal_manifold",
     "controller.options.jacobian_at": "measured"},
    {"controller.force_extension": "integral"},
    {"controller.force_extension": "composite"},
    {"controller.force_extension": "normal_adaptive"},
    {"controller.kind": "no_adaptation", "controller.force_extension": "normal_adaptive"},
    {"controller.kind": "computed_torque"},
    {"controller.kind": "computed_torque", "controller.options.evaluate_at": "nominal_manifold",
     "controller.options.jacobian_at": "measured"},
]  # fmt: skip


def close(a, b, rtol: float = RTOL) -> None:
    """|a − b| ≤ rtol · max(1, max|b|) entry-wise."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    scale = max(1.0, float(np.max(np.abs(b))) if b.size else 1.0)
    assert np.max(np.abs(a - b), initial=0.0) <= rtol * scale, np.max(np.abs(a - b))


def controller(example: str, overrides: dict | None = None):
    sim = build_simulation(example, overrides={"simulation.duration": 0.01, **(overrides or {})})
    return sim.controller


def near_manifold(c, rng, t: float, spread: float = 0.05):
    """A state near φ*(·, t) = 0: ψ* from a random q1 near reference_q, then a small offset."""
    part = c.partition
    q1 = c.reference_q[part.q1] + spread * rng.standard_normal(c.n - c.m)
    q = c.on_manifold(q1, t, q2_guess=c.reference_q[part.q2])
    return q + 1e-3 * rng.standard_normal(c.n), rng.standard_normal(c.n)


def random_state(ctrl, rng) -> np.ndarray:
    """x_c near x_c(t0), with θ̂ (and θ̂_n) pushed into the band where the projection acts."""
    x = ctrl.initial_state() + 0.3 * rng.standard_normal(ctrl.state_size)
    if ctrl.kind == "computed_torque":  # x_c = z = ∫λ̃ dt
        return x
    bound = ctrl.projection.M
    x[0] = bound[0] * 1.01  # beyond M_0: (11)'s third case for ρ_0 > 0
    if ctrl.normal_adaptation is not None:
        x[ctrl.r + ctrl.m] = -bound[0] * 1.01
    return x


@needs_core
@pytest.mark.parametrize("example", ["paper_two_link", "panda_plane"])
@pytest.mark.parametrize("overrides", VARIANTS)
def test_compute_and_derivative_agree(example, overrides):
    """τ, every signal (names and order) and ẋ_c at random states."""
    ctrl = controller(example, overrides)
    fast = compile_controller(ctrl)
    assert isinstance(fast, CompiledController) and fast.reference is ctrl
    assert fast.state_size == ctrl.state_size
    assert fast.state_labels() == ctrl.state_labels()
    np.testing.assert_array_equal(fast.initial_state(), ctrl.initial_state())
    rng = np.random.default_rng(11)
    for t in (0.0, 0.37, 2.1):
        q, dq = near_manifold(ctrl.constraint, rng, t, spread=0.05 if ctrl.n == 2 else 0.02)
        x = random_state(ctrl, rng)
        lam = 5.0 + rng.standard_normal(ctrl.m)
        ref, got = ctrl.compute(t, q, dq, x), fast.compute(t, q, dq, x)
        close(got.tau, ref.tau)
        assert got.t == ref.t
        assert list(got.signals) == list(ref.signals)
        for name, value in ref.signals.items():
            close(got.signals[name], value)
        close(fast.derivative(got, lam), ctrl.derivative(ref, lam))


@needs_core
@pytest.mark.parametrize("example", ["paper_two_link", "panda_plane"])
@pytest.mark.parametrize(
    "overrides",
    [{}, {"controller.force_extension": "integral"},
     {"controller.force_extension": "normal_adaptive"}, {"controller.kind": "computed_torque"}],
)  # fmt: skip
def test_a_sequence_of_steps_agrees(example, overrides):
    """step(): τ of each period and x_c after it, over 30 periods of 1 ms, and last_output."""
    ctrl = controller(example, overrides)
    fast = compile_controller(ctrl)
    rng = np.random.default_rng(12)
    x0 = random_state(ctrl, rng)
    ctrl.reset(x0)
    fast.reset(x0)
    assert fast.last_output is None
    q, dq = near_manifold(ctrl.constraint, rng, 0.0, spread=0.02)
    dt = 1e-3
    for k in range(30):
        t = k * dt
        meas = Measurement(q + 1e-4 * rng.standard_normal(ctrl.n), dq,
                           4.0 + rng.standard_normal(ctrl.m))  # fmt: skip
        close(fast.step(meas, t, dt), ctrl.step(meas, t, dt))
        close(fast.state, ctrl.state)
        q = q + dt * dq
    assert not np.array_equal(fast.state, x0)  # the state moved
    out, ref = fast.last_output, ctrl.last_output
    assert out.t == ref.t and list(out.signals) == list(ref.signals)
    for name, value in ref.signals.items():
        close(out.signals[name], value)


def _raised(fn):
    try:
        fn()
    except Exception as exc:  # the class is what is compared
        return type(exc)
    raise AssertionError("no exception")


@needs_core
def test_bad_input_raises_what_python_raises():
    """Wrong sizes, NaN, a wrong state: the Python controller's exception classes."""
    ctrl = controller("paper_two_link")
    fast = compile_controller(ctrl)
    q, dq, x = np.array([0.3, 0.2]), np.zeros(2), ctrl.initial_state()
    lam = np.array([5.0])
    cases = [
        lambda c: c.compute(0.0, np.zeros(3), dq, x),
        lambda c: c.compute(0.0, np.array([np.nan, 0.2]), dq, x),
        lambda c: c.compute(0.0, q, np.array([0.0, np.inf]), x),
        lambda c: c.compute(0.0, q, dq, x[:-1]),
        lambda c: c.compute(0.0, q, dq, np.full_like(x, np.nan)),
        lambda c: c.derivative(c.compute(0.0, q, dq, x), np.array([np.nan])),
        lambda c: c.derivative(c.compute(0.0, q, dq, x), np.ones(2)),
        lambda c: c.step(Measurement(np.zeros(3), dq, lam), 0.0, 1e-3),
        lambda c: c.step(Measurement(q, dq, np.array([np.nan])), 0.0, 1e-3),
        lambda c: c.compute(0.0, np.array([np.pi, 0.0]), dq, x),  # no ψ*(q1): ControlError
    ]
    for case in cases:
        expected = _raised(lambda case=case: case(ctrl))
        assert _raised(lambda case=case: case(fast)) is expected


@needs_core
def test_inputs_python_accepts_are_accepted_alike():
    """Lists, integer arrays, a 0-d λ when m = 1: the reference's conversions, the same τ."""
    ctrl = controller("paper_two_link")
    fast = compile_controller(ctrl)
    q = [0.3, 0.2]
    for meas in (
        Measurement(q, np.array([0, 1]), 5.0),
        Measurement(np.array(q), [0.0, 0.1], np.array(4.0)),
        Measurement(np.array(q), np.zeros(2), [4.0]),
    ):
        ctrl.reset()
        fast.reset()
        close(fast.step(meas, 0.1, 1e-3), ctrl.step(meas, 0.1, 1e-3))
        close(fast.state, ctrl.state)
    for bad in (np.zeros((2, 1)), np.zeros((1, 2)), "q", None):  # shapes as_vector refuses
        expected = _raised(lambda bad=bad: ctrl.step(Measurement(bad, q, 5.0), 0.0, 1e-3))
        assert _raised(lambda bad=bad: fast.step(Measurement(bad, q, 5.0), 0.0, 1e-3)) is expected


@needs_core
def test_what_the_core_cannot_mirror_is_a_backend_error():
    """A user's subclass, a user's Controller, and a reference signal the core does not have."""
    ctrl = controller("paper_two_link")
    mine = copy.copy(ctrl)
    mine.__class__ = type("MyLaw", (RobustAdaptiveController,), {})
    assert law_unsupported(mine) == "controller MyLaw"
    with pytest.raises(BackendError, match="controller MyLaw"):
        compile_controller(mine)
    with pytest.raises(BackendError, match="is not a Controller"):
        compile_controller(object())
    other = copy.copy(ctrl)
    other.q1d = FunctionSignal(lambda t: np.zeros(ctrl.n1))  # a user's function of t
    with pytest.raises(BackendError, match=r"desired\.q1 is a FunctionSignal"):
        compile_controller(other)


@needs_core
def test_a_controller_on_a_python_kind_constraint_is_a_backend_error():
    """#29 (14): compile_controller on a user's φ raised AttributeError (no frame_id)."""
    sim = build_simulation(
        "examples/paper_ellipse_python.toml",
        overrides={"simulation.duration": 0.1, "simulation.backend": "python"},
    )
    assert law_unsupported(sim.controller).startswith("the nominal constraint kind")
    with pytest.raises(BackendError, match="the core cannot mirror the nominal constraint kind"):
        compile_controller(sim.controller)


@needs_core
@pytest.mark.parametrize("example", ["paper_two_link", "panda_plane"])
def test_computed_torque_on_the_parameterisation_agrees(example):
    """ComputedTorqueController(model="parameterization"): τ = Y(q, q̇, q̇, a) θ̂(0) − A*ᵀ(…)."""
    ref = controller(example, {"controller.kind": "computed_torque"})
    ctrl = ComputedTorqueController(
        ref.robot, ref.parameterization, ref.constraint, ref.q1d, ref.lambda_d, ref.gains,
        ref.options, model="parameterization",
    )  # fmt: skip
    fast = compile_controller(ctrl)
    rng = np.random.default_rng(13)
    for t in (0.0, 0.8):
        q, dq = near_manifold(ctrl.constraint, rng, t, spread=0.02)
        x = rng.standard_normal(ctrl.m)
        out, got = ctrl.compute(t, q, dq, x), fast.compute(t, q, dq, x)
        assert np.abs(out.tau - ref.compute(t, q, dq, x).tau).max() > 1e-9  # another τ
        close(got.tau, out.tau)
        lam = 5.0 + rng.standard_normal(ctrl.m)
        close(fast.derivative(got, lam), ctrl.derivative(out, lam))


def test_a_missing_core_is_a_backend_error(monkeypatch):
    monkeypatch.setattr(control_compiled, "core_module", lambda: (None, "not built (test)"))
    with pytest.raises(BackendError, match=r"not built \(test\)"):
        compile_controller(controller("paper_two_link"))
