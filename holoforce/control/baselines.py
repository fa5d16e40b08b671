"""Baselines in the same API, to show what the paper's law buys (issue #5).

* :class:`NoRobustController` — the paper's law without the auxiliary term: v_a = 0 in (9).
* :class:`NoAdaptationController` — the paper's law with Γ = 0: θ̂ stays at θ̂(0).
* :class:`ComputedTorqueController` — a classical reduced-order computed-torque motion/force
  law on the nominal model (McClamroch & Wang 1988 style). With q̈ = J q̈1 + J̇ q̇1 + v̇ on the
  constraint and the desired reduced acceleration a1 = q̈1d + Kd ė_m + Kp e_m,

      τ = M*(q) (J* a1 + J̇* q̇1 + v̇*) + h*(q, q̇) − A*ᵀ (λd + ki ∫λ̃ dt),

  where M*, h* = C*q̇ + g* are the nominal robot's (Pinocchio) and ∫λ̃ is the internal state
  (ż = λ̃ = λd − λ). On an exact model the plant then gives ë_m + Kd ė_m + Kp e_m = 0 and
  λ = λd + ki z, so ż = −ki z: both errors vanish. τ does not depend on λ.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import ControlError, format_choices
from ..robot import Robot
from ..signals import Signal
from .controller import ControlOutput
from .errors import motion_errors
from .gains import Gains
from .law import MotionForceController, RobustAdaptiveController
from .options import LawOptions

#: Where the computed-torque law takes M* and h* from.
CT_MODELS = ("robot", "parameterization")


class NoRobustController(RobustAdaptiveController):
    """Baseline (a): the paper's law (9), (10), (5) without v_a (13)."""

    use_robust = False
    kind = "no_robust"


class NoAdaptationController(RobustAdaptiveController):
    """Baseline (b): the paper's law with Γ = 0, so θ̂ = θ̂(0) for all t."""

    adapt = False
    kind = "no_adaptation"


class ComputedTorqueController(MotionForceController):
    """Baseline (c): reduced-order computed torque with integral force feedback.

    Args:
        robot: the *nominal* robot; its Pinocchio M(q) and h(q, q̇) are the model.
        parameterization: only used with ``model="parameterization"`` (then
            M* a + h* = Y(q, q̇, q̇, a) θ̂(0)), and for the logged ``theta_hat``.
        constraint, q1d, lambda_d: as for :class:`RobustAdaptiveController`.
        gains: :class:`Gains`; uses ``Kp``, ``Kd`` (default Λm², 2Λm) and ``ki`` (default kf).
        options: :class:`LawOptions` (``evaluate_at``, ``jacobian_at`` apply).
        model: ``"robot"`` (default) or ``"parameterization"``.

    Internal state: z = ∫λ̃ dt (m). Logged ``e_f`` is zero (there is no force filter) and
    ``theta_hat`` is the fixed θ̂(0); ``lam_int`` is z.
    """

    kind = "computed_torque"
    needs_v_dot = True

    def __init__(
        self,
        robot: Robot,
        parameterization: Any,
        constraint: Any,
        q1d: Signal | Any,
        lambda_d: Signal | Any,
        gains: Gains | dict,
        options: LawOptions | dict | None = None,
        model: str = "robot",
    ) -> None:
        if model not in CT_MODELS:
            raise ControlError(
                f"unknown computed-torque model {model!r}; valid: {format_choices(CT_MODELS)}"
            )
        if model == "parameterization" and parameterization is None:
            raise ControlError("model='parameterization' needs a parameterisation")
        super().__init__(robot, parameterization, constraint, q1d, lambda_d, gains, options)
        self.model = model
        self.state_size = self.m
        g = self.gains
        self._Kp, self._Kd, self._ki = g.Kp, g.Kd, float(g.ki)
        self._theta0 = g.theta0.copy()

    def initial_state(self) -> np.ndarray:
        """z(t0) = 0."""
        return np.zeros(self.m)

    def state_labels(self) -> list[str]:
        return [f"lam_int[{i}]" for i in range(self.m)]

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, x: np.ndarray) -> ControlOutput:
        """τ = M*(J* a1 + J̇* q̇1 + v̇*) + h* − A*ᵀ(λd + ki z)."""
        t = float(t)
        z = self.check_x(x)
        q, dq = self.check_q_dq(q, dq)
        nom = self.nominal_terms(q, dq, t)
        q_e, dq_e = nom.q, nom.dq
        q1d, dq1d, ddq1d, lam_d = self.references(t)
        q1, dq1 = q_e[self._q1_idx], dq_e[self._q1_idx]
        e_m, de_m, _, _, s = motion_errors(q1, dq1, q1d, dq1d, ddq1d, self.gains.Lambda_m)
        a1 = ddq1d + self._Kd @ de_m + self._Kp @ e_m
        a = nom.J @ a1 + nom.J_dot @ dq1 + nom.v_dot  # desired q̈ on the constraint
        A = nom.A
        if self.model == "robot":
            tau = self.robot.mass_matrix(q_e) @ a + self.robot.bias(q_e, dq_e)
        else:
            Y = self.parameterization.regressor(q_e, dq_e, dq_e, a)
            tau = Y @ self._theta0
        tau = tau - A.T @ (lam_d + self._ki * z)
        self._check_tau(tau, t)
        signals = {
            "e_m": e_m,
            "s": s,
            "q1d": q1d,
            "dq1d": dq1d,
            "lam_d": lam_d,
            "e_f": np.zeros(self.m),
            "theta_hat": self._theta0.copy(),
            "v_a": np.zeros(self.n1),
            "lam_int": z.copy(),
        }
        return ControlOutput(tau, t, z, signals, {"nominal": nom})

    def derivative(self, out: ControlOutput, lam: np.ndarray) -> np.ndarray:
        """ż = λ̃ = λd − λ."""
        lam = self.check_lambda(lam)
        return out.signals["lam_d"] - lam
