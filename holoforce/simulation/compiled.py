"""The compiled backend: the same closed loop run by ``holoforce._core`` (C++, Pinocchio's C++ API).

Python is the reference (rfc/0008-performance.md, "The compiled core"). ``simulation.backend``
picks the path:

* ``"python"`` — the Python closed loop (:func:`holoforce.simulation.closed_loop.run`);
* ``"compiled"`` — the compiled one, or :class:`~holoforce.exceptions.BackendError` naming what
  it cannot run (the core not built, built against another Pinocchio, a feature not compiled);
* ``"auto"`` (default) — compiled where the scenario allows it, else Python with the reason.

:func:`unsupported` is the ONE place that decides what the compiled path runs; the log's
``meta["backend"]`` and the run's summary say which path ran and why. Both paths share the
model (passed through Pinocchio's serialisation, so locked joints and perturbed true robots
come along), the constraint's parameters, the resolved gains and the initial state, and fill
the same log arrays; the agreement tests (tests/test_core_*.py) hold them to 1e-9 over whole
runs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from ..constraints.plane import PlaneConstraint
from ..control.baselines import NoAdaptationController, NoRobustController
from ..control.law import RobustAdaptiveController
from ..exceptions import BackendError, DivergenceError, RunInterrupted
from ..models.paper_two_link import PaperTwoLinkParameterization
from ..robot.parameters import BaseParameterization, StandardParameterization
from ..signals import Constant, Signal, Sinusoid, Sum
from .closed_loop import ClosedLoop, SimulationOptions, run_meta
from .disturbance import SignalDisturbance
from .log import Log

if TYPE_CHECKING:  # pragma: no cover
    from .simulate import Simulation

#: Values of ``simulation.backend``.
BACKENDS = ("auto", "compiled", "python")

#: The controllers the compiled law mirrors (exact classes: a user's subclass runs in Python).
_COMPILED_LAWS = (RobustAdaptiveController, NoRobustController, NoAdaptationController)


def core_module() -> tuple[ModuleType | None, str]:
    """``(holoforce._core, "")`` when the compiled core can be used, else ``(None, reason)``.

    Pinocchio is imported first: the core links the ``pin`` wheel's libpinocchio, which the
    dynamic loader then finds already loaded. The core records the Pinocchio version it was
    compiled against; another version at run time makes it unavailable (ABI safety).
    """
    try:
        import pinocchio

        from .. import _core  # type: ignore[attr-defined]
    except ImportError as exc:
        return None, f"the compiled core is not built ({exc}); pip install -e . builds it"
    if pinocchio.__version__ != _core.PINOCCHIO_VERSION:
        return None, (
            f"the compiled core was built against Pinocchio {_core.PINOCCHIO_VERSION}, this is "
            f"Pinocchio {pinocchio.__version__}: reinstall holoforce to rebuild it"
        )
    return _core, ""


@dataclass(frozen=True)
class Backend:
    """The path a run takes: ``name`` ("compiled" or "python") and why (empty when asked)."""

    name: str
    reason: str = ""

    def describe(self) -> str:
        """``"compiled"`` or ``"python (reason)"`` (the summary line's text)."""
        return self.name if not self.reason else f"{self.name} ({self.reason})"

    def to_dict(self) -> dict:
        return {"name": self.name, "reason": self.reason}


def choose_backend(sim: Simulation) -> Backend:
    """The backend of a built simulation, per ``simulation.backend``.

    Raises:
        BackendError: ``backend = "compiled"`` and the compiled path cannot run it.
    """
    requested = sim.scenario.simulation.backend
    if requested == "python":
        return Backend("python", "simulation.backend = 'python'")
    core, reason = core_module()
    if core is not None:
        reason = unsupported(sim) or ""
    if not reason:
        return Backend("compiled")
    if requested == "compiled":
        raise BackendError(
            f"{sim.scenario.source}: simulation.backend = 'compiled' cannot run this scenario: "
            f"{reason}; use backend = 'auto' (falls back to Python) or 'python'"
        )
    return Backend("python", reason)


def unsupported(sim: Simulation) -> str | None:
    """Why the compiled path cannot run this simulation (None when it can).

    The one function that decides it: the typed scenario first, then what only the built
    objects tell (the constraint's kind, the signals' kinds).
    """
    scn = sim.scenario
    plant = scn.plant
    ctrl = scn.controller
    checks = (
        (plant.engine != "ideal", f"plant.engine = {plant.engine!r} (MuJoCo runs in Python)"),
        (
            any((plant.noise.q, plant.noise.dq, plant.noise.lam)),
            "measurement noise (plant.noise) is not compiled",
        ),
        (bool(plant.noise.force_lowpass_hz), "the force low-pass (plant.noise.force_lowpass_hz)"),
        (scn.simulation.solver != "kkt", f"simulation.solver = {scn.simulation.solver!r}"),
        (
            ctrl.kind not in ("paper", "no_robust", "no_adaptation"),
            f"controller.kind = {ctrl.kind!r}",
        ),
        (
            sim.controller.options.force_extension != "none",
            f"controller.force_extension = {sim.controller.options.force_extension!r}",
        ),
        (
            sim.controller.options.evaluate_at != "measured",
            f"controller.options.evaluate_at = {sim.controller.options.evaluate_at!r}",
        ),
        (
            _standard(sim.parameterization) is None
            and type(sim.parameterization) is not PaperTwoLinkParameterization,
            f"the parameterisation {type(sim.parameterization).__name__}",
        ),
        (type(sim.controller) not in _COMPILED_LAWS, f"controller {type(sim.controller).__name__}"),
    )
    for failed, reason in checks:
        if failed:
            return reason
    return _objects_unsupported(sim)


def _objects_unsupported(sim: Simulation) -> str | None:
    """The part of :func:`unsupported` that reads the built constraint, plant and signals."""
    for label, c in (("nominal", sim.constraint.nominal), ("true", sim.constraint.true)):
        if type(c) is not PlaneConstraint:
            return f"the {label} constraint kind {type(c).__name__} (only 'plane' is compiled)"
        if c.motion is not None and _flat_terms(c.motion.signal) is None:
            return f"the {label} constraint's motion signal {type(c.motion.signal).__name__}"
    plant = sim.plant
    if plant.constraint.robot is not plant.robot:
        return "the true constraint is written on another robot than the plant's"
    tf = plant.tangential_friction
    if tf is not None and tf.normal is None:
        return "surface friction without a constant normal"
    d = plant.disturbance
    if d is not None and (type(d) is not SignalDisturbance or _flat_terms(d.signal) is None):
        return f"the disturbance {type(d).__name__}"
    for what, sig in (("desired.q1", sim.q1d), ("desired.lambda", sim.lambda_d)):
        if type(sig) not in (Sinusoid, Constant):
            return f"{what} is a {type(sig).__name__} signal (sinusoids and constants are compiled)"
    return None


def _standard(param) -> tuple[StandardParameterization, list[int]] | None:
    """(the standard parameterisation, the base columns or []) of a standard or base one."""
    if type(param) is StandardParameterization:
        return param, []
    if type(param) is BaseParameterization and type(param.standard) is StandardParameterization:
        return param.standard, [int(i) for i in param.independent]
    return None


def _flat_terms(sig: Signal) -> list[Signal] | None:
    """The constants and sinusoids a signal sums (None when it has another kind)."""
    if type(sig) in (Sinusoid, Constant):
        return [sig]
    if type(sig) is Sum:
        a, b = _flat_terms(sig.a), _flat_terms(sig.b)
        return None if a is None or b is None else a + b
    return None


# --- the compiled objects, from the Python ones -----------------------------------------------


def core_signal(core: ModuleType, sig: Signal, size: int):
    """A ``_core.Signal`` with the terms of a constant, sinusoid or sum of them."""
    out = core.Signal(size)
    for term in _flat_terms(sig) or ():
        if type(term) is Constant:
            out.add_constant(np.broadcast_to(term.c, (size,)).astype(float))
        else:
            o, a, w, p = (
                np.broadcast_to(getattr(term, k), (size,)).astype(float)
                for k in ("offset", "amplitude", "omega", "phase")
            )
            out.add_sinusoid(o, a, w, p)
    return out


def core_constraint(core: ModuleType, c: PlaneConstraint):
    """A ``_core.Constraint`` with the plane's parameters and the robot's serialised model."""
    cc = core.Constraint(c.robot.model.saveToString())
    cc.name, cc.kind, cc.m = c.name, c.kind, c.m
    part = c.partition
    cc.q1, cc.q2 = part.q1.tolist(), part.q2.tolist()
    cc.frame_id = c.frame_id
    cc.local_point = np.asarray(c.local_point, dtype=float)
    cc.has_offset = bool(c._has_offset)
    cc.max_condition, cc.newton_tol = c.max_condition, c.newton_tol
    cc.newton_max_iter = c.newton_max_iter
    cc.curvature_bound = math.nan if c.curvature_bound is None else float(c.curvature_bound)
    cc.normal, cc.offset = np.asarray(c.normal, dtype=float), float(c.offset)
    cc.moving = c.motion is not None
    if c.motion is not None:
        cc.motion = core_signal(core, c.motion.signal, 1)
    return cc


def core_law(core: ModuleType, ctrl: RobustAdaptiveController):
    """A ``_core.Law`` with the controller's resolved gains (its own GainOperators' matrices)."""
    model = ctrl.constraint.robot.model.saveToString()  # the controller's Kinematics' robot
    law = core.Law(core_constraint(core, ctrl.constraint), model)
    law.n, law.m, law.n1, law.r = ctrl.n, ctrl.m, ctrl.n1, ctrl.r
    law.use_robust, law.adapt = bool(ctrl.use_robust), bool(ctrl.adapt)
    law.jacobian_at_measured = ctrl.options.jacobian_at == "measured"
    proj = ctrl.projection
    law.projection = proj.kind
    law.M, law.M2, law.inv_den = proj.M, proj._M2, proj._inv_den
    law.coefficient, law.km, law.kf = ctrl._robust.coefficient, ctrl._robust.km, ctrl._kf
    law.y2_fixed = math.nan if ctrl._y2_fixed is None else ctrl._y2_fixed
    param = ctrl.parameterization
    standard = _standard(param)
    if standard is not None:  # Pinocchio's regressor of the model it was built on
        std, columns = standard
        law.set_standard(std.model.saveToString(), std.friction, std.armature, columns)
    else:
        law.kappa, law.g = param.kappa, param.g
    for name, op in (
        ("Lambda_m", ctrl._Lm),
        ("K", ctrl._K),
        ("Gamma", ctrl._Gamma),
        ("two_Pm", ctrl._robust.two_Pm),
        ("filter", ctrl._filter),
    ):
        law.set_gain(name, op.matrix)
    law.q1d = core_signal(core, ctrl.q1d, ctrl.n1)
    law.lambda_d = core_signal(core, ctrl.lambda_d, ctrl.m)
    return law


def core_plant(core: ModuleType, plant):
    """A ``_core.Plant`` with the true robot's model, friction, surface friction, disturbance."""
    p = core.Plant(core_constraint(core, plant.constraint), plant.robot.model.saveToString())
    p.two_alpha, p.beta_sq = plant._two_alpha, plant._beta_sq
    u = plant.unstructured
    p.u_mass, p.u_coriolis, p.u_gravity = u.mass, u.coriolis, u.gravity
    p.projection_tol, p.projection_iterations = plant.projection_tol, plant.projection_iterations
    f = plant.friction
    if f is not None:
        p.has_friction, p.has_stribeck = True, bool(f._has_stribeck)
        p.viscous, p.coulomb, p.stribeck = f.viscous, f.coulomb, f.stribeck_magnitude
        p.neg_inv_vs = f._neg_inv_vs
        p.stick_slip, p.stick_velocity = f.model == "stick_slip", f.stick_velocity
        p.breakaway = f.breakaway
        p.stick_alpha = plant.alpha if plant.alpha > 0 else 20.0  # TruePlant._solve_stuck
    tf = plant.tangential_friction
    if tf is not None:
        p.has_tangential, p.tangential_normal_dir = True, tf.direction == "normal"
        p.tangential_frame = plant.robot.frame_id(tf.frame)
        p.tangential_point, p.tangential_offset = tf.local_point, bool(tf._has_offset)
        p.tangential_n, p.t_coulomb, p.t_viscous = tf.normal, tf.coulomb, tf.viscous
    if plant.disturbance is not None:
        p.has_disturbance = True
        p.disturbance = core_signal(core, plant.disturbance.signal, plant.n)
    return p


# --- the run ----------------------------------------------------------------------------------


def _layout(loop: ClosedLoop) -> list[tuple[str, int]]:
    """The log row of the compiled run (core.cpp Run::append_row), name and width."""
    n, m = loop.n, loop.m
    n1, r = n - m, loop.controller.r
    return [
        ("t", 1), ("q", n), ("dq", n), ("lam", m), ("lam_d", m), ("q1d", n1), ("dq1d", n1),
        ("tau", n), ("theta_hat", r), ("e_m", n1), ("s", n1), ("e_f", m), ("phi", m),
        ("lam_meas", m), ("v_a", n1),
    ]  # fmt: skip


def _log(loop: ClosedLoop, rows: np.ndarray, meta: dict) -> Log:
    """The :class:`Log` of the compiled rows (the same arrays, shapes and order as Python's)."""
    arrays, start = {}, 0
    for name, width in _layout(loop):
        block = rows[:, start : start + width]
        arrays[name] = np.ascontiguousarray(block[:, 0] if name == "t" else block)
        start += width
    extra = {k: arrays.pop(k) for k in ("lam_meas", "v_a")}
    return Log(**arrays, extra=extra, meta=meta)


def run_compiled(sim: Simulation, progress=None, core: ModuleType | None = None) -> Log:
    """The closed loop of ``sim`` run by the compiled core (the same contract as
    :func:`holoforce.simulation.closed_loop.run`: a DivergenceError keeps the partial log).
    """
    if core is None:
        core, reason = core_module()
        if core is None:
            raise BackendError(reason)
    loop, options = sim.loop, sim.options
    xc0 = np.asarray(loop.controller.initial_state(), dtype=float).reshape(-1)
    runner = core.Run(
        core_law(core, loop.controller), core_plant(core, loop.plant),
        loop.pack(sim.q0, sim.dq0, xc0),
    )  # fmt: skip
    _configure(runner, options)
    meta = run_meta(loop, options, sim.meta)
    h, n_steps, t0 = options.step, options.n_steps, options.t0
    report_every = max(1, n_steps // 200)
    wall = time.perf_counter()

    def partial(message: str) -> Log | None:
        meta["wall_time"] = time.perf_counter() - wall
        meta["diverged"] = {"time": runner.t, "message": message}
        return _log(loop, runner.rows(), meta) if runner.n_rows else None

    try:
        while not runner.done:
            runner.advance(report_every)
            if progress is not None and not runner.done:
                progress(t0 + runner.k * h, t0 + n_steps * h)
    except KeyboardInterrupt as exc:  # Ctrl-C between chunks: keep what was simulated
        log = partial("interrupted (Ctrl-C)")
        t = runner.t
        raise RunInterrupted(f"interrupted at t = {t:.6g} s", log=log, time=t) from exc
    if runner.status:
        message = runner.message if runner.status == "diverged" else (
            f"{runner.status}: {runner.message}"
        )  # fmt: skip
        raise DivergenceError(
            f"the run diverged at t = {runner.t:.6g} s: {message}", log=partial(message),
            time=runner.t,
        )  # fmt: skip
    meta["wall_time"] = time.perf_counter() - wall
    if progress is not None:
        progress(runner.t, runner.t)
    return _log(loop, runner.rows(), meta)


def _configure(runner, options: SimulationOptions) -> None:
    runner.configure(
        options.step, options.t0, options.n_steps, options.steps_per_sample, options.log_every,
        options.integrator, options.max_residual, options.max_torque, options.project_every_step,
    )  # fmt: skip
