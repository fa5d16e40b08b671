"""Fixed-step integrators for the stacked closed-loop state X = [q, q̇, x_c, λ_s].

An integrator advances ẋ = f(t, x) by one step h. ``f`` returns ``(ẋ, aux)``; the first
stage's ``aux`` (τ, λ, signals at the start of the step) is what the simulator logs, so it is
passed in as ``first`` to avoid evaluating f twice at (t, x).

* :class:`RK4` — classical Runge–Kutta, 4th order, 4 evaluations per step (the default);
* :class:`RK2` — explicit midpoint, 2nd order, 2 evaluations;
* :class:`SemiImplicitEuler` — symplectic Euler on (q, q̇) (q̇ first, then q with the new
  q̇), explicit Euler on the rest; 1st order, 1 evaluation.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from ..exceptions import SimulationError
from ..scenario.simulation import INTEGRATORS
from ..scenario.simulation import Integrator as IntegratorKind

__all__ = ["INTEGRATORS", "RK2", "RK4", "Integrator", "SemiImplicitEuler", "make_integrator"]

#: f(t, x) -> (ẋ, aux)
Rhs = Callable[[float, np.ndarray], tuple[np.ndarray, object]]


class Integrator(ABC):
    """One fixed step x(t) → x(t + h) of ẋ = f(t, x)."""

    name: str = ""
    order: int = 0
    stages: int = 0

    @abstractmethod
    def step(self, f: Rhs, t: float, x: np.ndarray, h: float, first: np.ndarray) -> np.ndarray:
        """x(t + h), given ``first`` = f(t, x)[0]."""


class RK4(Integrator):
    """Classical 4th-order Runge–Kutta."""

    name, order, stages = "rk4", 4, 4

    def step(self, f: Rhs, t: float, x: np.ndarray, h: float, first: np.ndarray) -> np.ndarray:
        k1 = first
        k2 = f(t + 0.5 * h, x + (0.5 * h) * k1)[0]
        k3 = f(t + 0.5 * h, x + (0.5 * h) * k2)[0]
        k4 = f(t + h, x + h * k3)[0]
        return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


class RK2(Integrator):
    """Explicit midpoint rule (2nd order)."""

    name, order, stages = "rk2", 2, 2

    def step(self, f: Rhs, t: float, x: np.ndarray, h: float, first: np.ndarray) -> np.ndarray:
        k2 = f(t + 0.5 * h, x + (0.5 * h) * first)[0]
        return x + h * k2


class SemiImplicitEuler(Integrator):
    """Symplectic Euler: q̇ ← q̇ + h q̈(q, q̇); q ← q + h q̇(new); other states explicit Euler.

    Args:
        n: size of q (and of q̇), the first 2n entries of the state.
    """

    name, order, stages = "semi_implicit_euler", 1, 1

    def __init__(self, n: int) -> None:
        self.n = int(n)

    def step(self, f: Rhs, t: float, x: np.ndarray, h: float, first: np.ndarray) -> np.ndarray:
        n = self.n
        out = x + h * first
        out[:n] = x[:n] + h * out[n : 2 * n]
        return out


def make_integrator(name: str, n: int) -> Integrator:
    """An integrator by name (``simulation.integrator``: one of
    :class:`~holoforce.scenario.simulation.Integrator`); ``n`` is the size of q (for the
    semi-implicit split)."""
    schemes = {IntegratorKind.RK4: RK4, IntegratorKind.RK2: RK2}
    if name in schemes:
        return schemes[IntegratorKind(name)]()
    if name == IntegratorKind.SEMI_IMPLICIT_EULER:
        return SemiImplicitEuler(n)
    raise SimulationError(f"unknown integrator {name!r}; valid: {list(INTEGRATORS)}")
