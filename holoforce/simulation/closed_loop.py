"""The closed loop of a controller and the true plant, integrated with a fixed step.

The stacked state is X = [q, q̇, x_c, λ_s] (λ_s only with a force-sensor low-pass). Per
evaluation of ẋ = f(t, X) with the controller *continuous* (the default, as
docs/example.md#integration):

1. the measurement (q + n_q, q̇ + n_q̇) — noise held over the step;
2. τ and the logged signals from ``controller.compute``;
3. q̈, λ from the plant (KKT with Baumgarte stabilisation);
4. the measured force λ_m = (λ_s or λ) + n_λ, and ẋ_c = ``controller.derivative(out, λ_m)``;
5. λ̇_s = ω_c (λ − λ_s).

With a *sampled* controller (``control_rate`` > 0, zero-order hold) steps 1, 2 and 4 run only
at the samples t_k = k T: τ is held over [t_k, t_k + T) and x_c jumps by T ẋ_c at the sample
(as ``Controller.step`` does on a real robot); the plant and λ_s are integrated in between.
The step h must divide T.

After each step (q, q̇) may be projected back onto the true constraint. The run stops with
:class:`~holoforce.exceptions.DivergenceError` (keeping the log so far) on a non-finite state,
|φ| beyond ``max_residual``, |τ| beyond ``max_torque``, or a failure of the plant or controller.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from ..control.controller import Controller, ControlOutput
from ..exceptions import (
    DivergenceError,
    HoloforceError,
    RunInterrupted,
    SimulationError,
    UserCodeError,
)
from ..scenario.fields import check_values
from ..scenario.simulation import Integrator, SimulationSpec
from ..signals import Signal
from ..usercode import USER_ERRORS, describe, from_signal, user_function
from .integrator import make_integrator
from .log import REQUIRED, Log, LogRecorder
from .noise import ForceLowPass, MeasurementNoise, NoiseSample
from .plant import TruePlant
from .progress import Progress

#: The references a controller of holoforce.control logs (reused by the log rows).
_REFERENCES = frozenset({"q1d", "dq1d", "lam_d"})

#: Signals of a ControlOutput that the simulator computes itself from the true state.
_SIMULATOR_SIGNALS = frozenset({"e_m", "q1d", "dq1d", "lam_d", "lam", "phi", "tau"})


#: The keys of ``[simulation]`` that make the run's options (:class:`SimulationOptions`).
RUN_KEYS = (
    "duration", "step", "control_rate", "integrator", "log_every", "max_residual",
    "max_torque", "project_every_step",
)  # fmt: skip


@dataclass(frozen=True)
class SimulationOptions:
    """How to integrate a run.

    Attributes:
        duration: simulated time (s), a multiple of ``step``.
        step: integration step h (s).
        control_rate: controller rate (Hz); 0 evaluates the controller inside the RHS.
        integrator: ``"rk4"``, ``"rk2"`` or ``"semi_implicit_euler"``.
        log_every: log one step in ``log_every`` (the last one is always logged).
        max_residual: largest |φ_true| before the run is declared diverged.
        max_torque: largest |τ_i| before the run is declared diverged.
        project_every_step: project (q, q̇) onto the true constraint after each step.
        t0: initial time.
    """

    duration: float = SimulationSpec.duration
    step: float = SimulationSpec.step
    control_rate: float = SimulationSpec.control_rate
    integrator: str = SimulationSpec.integrator
    log_every: int = SimulationSpec.log_every
    max_residual: float = SimulationSpec.max_residual
    max_torque: float = SimulationSpec.max_torque
    project_every_step: bool = SimulationSpec.project_every_step
    t0: float = 0.0

    def __post_init__(self) -> None:
        values = {k: getattr(self, k) for k in RUN_KEYS}
        check_values(SimulationSpec, values, SimulationError, "simulation")  # the record's rules
        if not math.isfinite(self.t0):
            raise SimulationError(f"simulation t0 must be finite, got {self.t0}")
        object.__setattr__(self, "integrator", Integrator(self.integrator))
        self.n_steps  # noqa: B018 - validates duration / step
        self.steps_per_sample  # noqa: B018

    @property
    def n_steps(self) -> int:
        """Number of integration steps, duration / step (must be an integer)."""
        k = round(self.duration / self.step)
        if k < 1 or abs(k * self.step - self.duration) > 1e-9 * max(1.0, self.duration):
            raise SimulationError(
                f"duration {self.duration:g} s is not a whole number of steps of {self.step:g} s"
            )
        return int(k)

    @property
    def steps_per_sample(self) -> int:
        """Integration steps per control period (0 for a continuous controller)."""
        if self.control_rate == 0:
            return 0
        period = 1.0 / self.control_rate
        if self.step > period * (1 + 1e-9):
            raise SimulationError(
                f"a step larger than the control period: step {self.step:g} s > 1/control_rate "
                f"= {period:g} s; use step <= {period:g}"
            )
        k = round(period / self.step)
        if abs(k * self.step - period) > 1e-9 * period:
            raise SimulationError(
                f"the step {self.step:g} s must divide the control period {period:g} s "
                f"(1/control_rate); e.g. step = {period / math.ceil(period / self.step):g}"
            )
        return int(k)

    @classmethod
    def from_record(cls, record: SimulationSpec) -> SimulationOptions:
        """The run's options from ``[simulation]`` (its step, duration, integrator, guards)."""
        return cls(**{k: getattr(record, k) for k in RUN_KEYS})

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class _Eval:
    """What one evaluation of the closed loop produces (the first stage's is logged)."""

    out: ControlOutput
    lam: np.ndarray
    lam_meas: np.ndarray
    phi: np.ndarray


class ClosedLoop:
    """Controller + true plant + sensors as one ODE over X = [q, q̇, x_c, λ_s].

    Args:
        plant: the true plant.
        controller: any :class:`~holoforce.control.controller.Controller`.
        q1d: the desired motion (size n − m), for the log (the controller has its own copy).
        lambda_d: the desired force (size m), for the log.
        noise: measurement noise (``None``: none).
        force_sensor: first-order low-pass of λ (``None``: the sensor reads λ).
    """

    def __init__(
        self,
        plant: TruePlant,
        controller: Controller,
        q1d: Signal,
        lambda_d: Signal,
        noise: MeasurementNoise | None = None,
        force_sensor: ForceLowPass | None = None,
    ) -> None:
        n, m = plant.n, plant.m
        if q1d.size != n - m or lambda_d.size != m:
            raise SimulationError(
                f"q1d must have size n - m = {n - m} and lambda_d size m = {m}, got "
                f"{q1d.size} and {lambda_d.size}"
            )
        if noise is not None and (noise.n != n or noise.m != m):
            raise SimulationError(f"noise is for n = {noise.n}, m = {noise.m}; plant has {n}, {m}")
        self.plant, self.controller = plant, controller
        self.q1d, self.lambda_d = q1d, lambda_d
        self.noise = noise if noise is not None and not noise.is_zero else None
        self.force_sensor = force_sensor
        self.n, self.m = n, m
        self.nc = int(controller.state_size)
        self.nl = m if force_sensor is not None else 0
        self.size = 2 * n + self.nc + self.nl
        self._sl_q = slice(0, n)
        self._sl_dq = slice(n, 2 * n)
        self._sl_xc = slice(2 * n, 2 * n + self.nc)
        self._sl_ls = slice(2 * n + self.nc, self.size)
        self._zero_noise = NoiseSample(np.zeros(n), np.zeros(n), np.zeros(m))
        self._tau_shape = (n,)
        # The paper's law and its baselines log q1d, q̇1d, λd of these very signals.
        self._shared_references = (
            getattr(controller, "q1d", None) is q1d
            and getattr(controller, "lambda_d", None) is lambda_d
            and type(controller).__module__.startswith("holoforce.control.")
        )
        self.measurement_noise = self._zero_noise  # current (held) draw
        self._held: ControlOutput | None = None  # zero-order hold

    # --- state layout -----------------------------------------------------------------------

    def pack(self, q, dq, xc, lam_s=None) -> np.ndarray:
        X = np.empty(self.size)
        X[self._sl_q], X[self._sl_dq], X[self._sl_xc] = q, dq, xc
        if self.nl:
            X[self._sl_ls] = lam_s
        return X

    def initial_state(self, t0: float, q0, dq0, xc0) -> np.ndarray:
        """X(t0); with a force low-pass, the sensor starts settled on the true λ(t0) under the
        controller's first torque (one noise draw made for it)."""
        lam_s0 = None
        if self.nl:
            self.draw_noise()
            out = self._control(t0, q0, dq0, xc0)
            lam_s0 = self.plant.solve(t0, q0, dq0, out.tau).lam
        return self.pack(q0, dq0, xc0, lam_s0)

    def noise_draws(self, n_steps: int, steps_per_sample: int) -> np.ndarray:
        """The measurement-noise draws :func:`run` makes over ``n_steps`` steps, in its order
        (one per control sample under a zero-order hold, else one per step and one at the end),
        from the noise's own generator, as rows [n_q, n_q̇, n_λ] ((0, 2n + m) without noise):
        what the compiled loop is given so that both paths see the same draws."""
        n, m = self.n, self.m
        if self.noise is None:
            return np.empty((0, 2 * n + m))
        count = -(-n_steps // steps_per_sample) if steps_per_sample > 0 else n_steps + 1
        rows = np.empty((count, 2 * n + m))
        for i in range(count):
            nz = self.noise.sample()
            rows[i, :n], rows[i, n : 2 * n], rows[i, 2 * n :] = nz.q, nz.dq, nz.lam
        return rows

    def unpack(self, X: np.ndarray):
        return X[self._sl_q], X[self._sl_dq], X[self._sl_xc], X[self._sl_ls]

    def draw_noise(self) -> None:
        """A new measurement-noise draw, held until the next call."""
        if self.noise is not None:
            self.measurement_noise = self.noise.sample()

    # --- the right-hand side ----------------------------------------------------------------

    def _control(self, t: float, q: np.ndarray, dq: np.ndarray, xc: np.ndarray) -> ControlOutput:
        if self.noise is not None:
            nz = self.measurement_noise
            q, dq = q + nz.q, dq + nz.dq
        out = self.controller.compute(t, q, dq, xc)
        tau = out.tau
        if getattr(tau, "shape", None) != self._tau_shape:
            raise SimulationError(
                f"controller {type(self.controller).__name__} returned tau of shape "
                f"{np.shape(tau)}, expected ({self.n},)"
            )
        return out

    def rhs(self, t: float, X: np.ndarray, held: bool = False) -> tuple[np.ndarray, _Eval]:
        """Ẋ and the evaluation at (t, X); ``held`` uses the zero-order-hold output."""
        n = self.n
        q, dq = X[:n], X[n : 2 * n]
        if held:
            assert self._held is not None
            out = self._held
        else:
            out = self._control(t, q, dq, X[self._sl_xc])
        sol = self.plant.solve(t, q, dq, out.tau)
        lam = sol.lam
        lam_meas = X[self._sl_ls] if self.nl else lam
        if self.noise is not None:
            lam_meas = lam_meas + self.measurement_noise.lam
        dX = np.empty(self.size)
        dX[:n] = dq
        dX[n : 2 * n] = sol.ddq
        if self.nc:
            dX[self._sl_xc] = 0.0 if held else self.controller.derivative(out, lam_meas)
        if self.nl:
            dX[self._sl_ls] = self.force_sensor.derivative(X[self._sl_ls], lam)
        return dX, _Eval(out, lam, lam_meas, sol.phi)

    def sample(self, t: float, X: np.ndarray, period: float) -> np.ndarray:
        """Zero-order hold at a control sample: τ from the state, then x_c ← x_c + T ẋ_c."""
        q, dq, xc, _ = self.unpack(X)
        self._held = self._control(t, q, dq, xc)
        if not self.nc:
            return X
        _, ev = self.rhs(t, X, held=True)
        X = X.copy()
        X[self._sl_xc] = xc + period * self.controller.derivative(self._held, ev.lam_meas)
        return X

    # --- logging ----------------------------------------------------------------------------

    def row(self, t: float, X: np.ndarray, ev: _Eval) -> dict[str, np.ndarray]:
        """One log row at (t, X) from its evaluation."""
        q, dq, _, _ = self.unpack(X)
        part = self.plant.constraint.partition
        sig = ev.out.signals
        if self._shared_references and ev.out.t == t and sig.keys() >= _REFERENCES:
            # The controller evaluated the same signal objects at this t (the same numbers).
            q1d, dq1d, lam_d = sig["q1d"], sig["dq1d"], sig["lam_d"]
        else:
            q1d, dq1d, lam_d = self.q1d.value(t), self.q1d.first(t), self.lambda_d.value(t)
        n1 = self.n - self.m
        row = {
            "t": t,
            "q": q,
            "dq": dq,
            "lam": ev.lam,
            "lam_d": lam_d,
            "q1d": q1d,
            "dq1d": dq1d,
            "tau": ev.out.tau,
            "theta_hat": _signal(sig, "theta_hat", None),
            "e_m": q1d - q[part.q1],
            "s": _signal(sig, "s", n1),
            "e_f": _signal(sig, "e_f", None),
            "phi": ev.phi,
            "lam_meas": ev.lam_meas,
        }
        for key, value in sig.items():
            if key not in REQUIRED and key not in _SIMULATOR_SIGNALS and key != "lam_meas":
                row[key] = np.atleast_1d(np.asarray(value, dtype=float))
        return row


def _signal(signals: dict, name: str, size: int | None) -> np.ndarray:
    """A controller signal as a 1-D array; missing: empty (size None) or NaN (size given)."""
    if name in signals:
        return np.atleast_1d(np.asarray(signals[name], dtype=float))
    return np.zeros(0) if size is None else np.full(size, np.nan)


def _finite(x: np.ndarray) -> bool:
    """Whether every entry is finite: a sum test (NaN or ±inf make it non-finite), then exact."""
    return math.isfinite(sum(x.tolist())) or bool(np.isfinite(x).all())


def _max_abs(x: np.ndarray) -> float:
    """max |x_i| (NaN if an entry is NaN), without NumPy's reduction overhead on small x."""
    values = x.tolist()
    if values and math.isfinite(sum(values)):
        return max(map(abs, values))
    return float(np.max(np.abs(x)))


def _problem(first: np.ndarray, ev: _Eval, options: SimulationOptions) -> str | None:
    """Why the state at the start of a step counts as diverged (None if it does not)."""
    if not _finite(first) or not _finite(ev.lam):
        return "the accelerations or λ are not finite"
    resid = _max_abs(ev.phi)
    if not resid <= options.max_residual:
        return f"|φ_true| = {resid:.3g} exceeds max_residual = {options.max_residual:g}"
    peak = _max_abs(ev.out.tau)
    if not peak <= options.max_torque:
        return f"|τ| = {peak:.3g} exceeds max_torque = {options.max_torque:g}"
    return None


def run_meta(loop: ClosedLoop, options: SimulationOptions, meta: dict | None) -> dict:
    """A copy of ``meta`` with the run's options, controller class, sizes and partition."""
    meta = dict(meta or {})
    meta.setdefault("simulation", options.to_dict())
    meta.setdefault("controller_class", type(loop.controller).__name__)
    meta.setdefault("n", loop.n)
    meta.setdefault("m", loop.m)
    part = loop.plant.constraint.partition
    meta.setdefault("partition", {"q1": part.q1.tolist(), "q2": part.q2.tolist()})
    return meta


def run(
    loop: ClosedLoop,
    q0: np.ndarray,
    dq0: np.ndarray,
    options: SimulationOptions,
    *,
    progress: Progress | None = None,
    meta: dict | None = None,
) -> Log:
    """Integrate the closed loop from (q0, q̇0) (already on the constraint) and log it.

    Raises:
        DivergenceError: the run diverged; ``.log`` holds the rows up to the failure and
            ``.time`` the time of the failure.
    """
    plant, n = loop.plant, loop.n
    integrator = make_integrator(options.integrator, n)
    h, n_steps = options.step, options.n_steps
    per_sample = options.steps_per_sample
    period = per_sample * h
    xc0 = np.asarray(loop.controller.initial_state(), dtype=float).reshape(-1)
    if xc0.shape != (loop.nc,):
        raise SimulationError(
            f"controller initial_state has shape {xc0.shape}, state_size is {loop.nc}"
        )
    meta = run_meta(loop, options, meta)

    t0 = options.t0
    X = loop.initial_state(t0, q0, dq0, xc0)
    rec = LogRecorder(capacity=n_steps // options.log_every + 2)
    report_every = max(1, n_steps // 200)
    wall = time.perf_counter()
    t = t0
    k = 0

    def partial(message: str):
        meta["wall_time"] = time.perf_counter() - wall
        meta["diverged"] = {"time": t, "message": message}
        return rec.build(meta) if rec.rows else None

    def fail(message: str, cause: Exception | None = None) -> DivergenceError:
        log = partial(message)
        err = DivergenceError(f"the run diverged at t = {t:.6g} s: {message}", log=log, time=t)
        err.__cause__ = cause
        return err

    def user_error(exc: BaseException) -> UserCodeError:
        where = user_function(exc)
        message = describe(exc) + (f", raised in {where}" if where else "")
        return UserCodeError(
            f"the run stopped at t = {t:.6g} s: {message}; the log up to then is kept",
            log=partial(message),
            time=t,
            function=where,
        )

    try:
        while True:
            t = t0 + k * h
            if not _finite(X):
                raise fail("the state is not finite (NaN or infinity)")
            held = per_sample > 0
            if held and k % per_sample == 0 and k < n_steps:
                loop.draw_noise()
                X = loop.sample(t, X, period)
            elif not held:
                loop.draw_noise()
            first, ev = loop.rhs(t, X, held=held)
            last = k == n_steps
            problem = _problem(first, ev, options)
            if problem or last or k % options.log_every == 0:
                rec.append(loop.row(t, X, ev))
            if problem:
                raise fail(problem)
            if last:
                break
            X = integrator.step(
                lambda s, x, held=held: loop.rhs(s, x, held=held), t, X, h, first
            )
            k += 1
            if options.project_every_step and _finite(X):
                q, dq, _, _ = loop.unpack(X)
                X[loop._sl_q], X[loop._sl_dq] = plant.project(q, dq, t0 + k * h)
            if progress is not None and k % report_every == 0:
                progress(t0 + k * h, t0 + n_steps * h)
    except DivergenceError:
        raise
    except (HoloforceError, np.linalg.LinAlgError, FloatingPointError) as exc:
        raise fail(f"{type(exc).__name__}: {exc}", exc) from exc
    except KeyboardInterrupt as exc:  # Ctrl-C: keep what was simulated
        if not from_signal(exc):  # raised by user code, not SIGINT: that code's failure
            raise user_error(exc) from exc
        log = partial("interrupted (Ctrl-C)")
        raise RunInterrupted(f"interrupted at t = {t:.6g} s", log=log, time=t) from exc
    except USER_ERRORS as exc:  # user code (a Python φ, a controller, sys.exit): keep the log
        raise user_error(exc) from exc
    meta["wall_time"] = time.perf_counter() - wall
    if progress is not None:
        progress(t, t)
    return rec.build(meta)
