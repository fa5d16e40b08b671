"""The controller interface shared by the paper's law, its baselines and the simulator.

A controller has an internal state x_c (for the paper's law: θ̂ and e_f) that evolves by an
ODE driven by the measurements. The torque depends on the state and on (q, q̇, t) only, not on
λ; λ enters only the state derivative (through the force filter (5)). So a simulator can

1. compute τ = :meth:`Controller.compute` (t, q, q̇, x_c).tau,
2. solve the plant for q̈ and λ under that τ,
3. integrate ẋ_c = :meth:`Controller.derivative` (output, λ) together with (q, q̇),

with no algebraic loop. On a real robot, :meth:`Controller.step` does the same at a fixed
rate with its own copy of x_c (forward Euler over the sample period).

The controller never imports the simulator: it only sees :class:`Measurement`-like data.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Measurement:
    """What a real robot measures at time t: joint positions, velocities, constraint force."""

    q: np.ndarray
    dq: np.ndarray
    lam: np.ndarray


@dataclass
class ControlOutput:
    """The result of one evaluation of a controller.

    Attributes:
        tau: joint torques (n,).
        signals: named intermediate signals for logging (e.g. ``e_m``, ``s``, ``lam_d``,
            ``q1d``, ``dq1d``, ``v_a``); each a 1-D array.
        cache: anything :meth:`Controller.derivative` needs from the same evaluation.
    """

    tau: np.ndarray
    t: float
    x: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    cache: dict[str, object] = field(default_factory=dict, repr=False)


class Controller(ABC):
    """A motion/force controller with internal state x_c ∈ R^{state_size}."""

    #: Size of the internal state vector x_c (0 for a static law).
    state_size: int = 0

    @abstractmethod
    def initial_state(self) -> np.ndarray:
        """x_c(t0)."""

    @abstractmethod
    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, x: np.ndarray) -> ControlOutput:
        """τ and the logged signals at (t, q, q̇) with internal state x."""

    @abstractmethod
    def derivative(self, out: ControlOutput, lam: np.ndarray) -> np.ndarray:
        """ẋ_c given the evaluation ``out`` and the measured constraint force λ."""

    def state_labels(self) -> list[str]:
        """Names of the entries of x_c (for logs and plots)."""
        return [f"x{i}" for i in range(self.state_size)]

    # --- stand-alone use, as on a real robot ------------------------------------------------

    def reset(self, x: np.ndarray | None = None) -> None:
        """Start :meth:`step` from ``x`` (default: :meth:`initial_state`)."""
        self._x = self.initial_state() if x is None else np.array(x, dtype=float)

    def step(self, measurement: Measurement, t: float, dt: float) -> np.ndarray:
        """One control period: τ from the current state, then x_c ← x_c + dt ẋ_c."""
        if not hasattr(self, "_x"):
            self.reset()
        out = self.compute(t, measurement.q, measurement.dq, self._x)
        if self.state_size:
            self._x = self._x + dt * self.derivative(out, measurement.lam)
        self.last_output = out
        return out.tau

    @property
    def state(self) -> np.ndarray:
        """The internal state x_c used by :meth:`step`."""
        if not hasattr(self, "_x"):
            self.reset()
        return self._x
