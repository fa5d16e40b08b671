"""Measurement noise on q, q̇, λ and the force sensor's first-order low-pass.

Noise is white and Gaussian, drawn from a seeded :class:`numpy.random.Generator` (the same
seed gives the same run). It is drawn once per integration step (once per control sample
with a sampled controller) and held over the step, so that every stage of a Runge–Kutta
step sees the same measurement (a noise that changed between stages would not be a
function of time and would break the integrator's order).

The force sensor may be a first-order low-pass of the true λ, λ̇_s = ω_c (λ − λ_s) with
ω_c = 2π f_c; its state λ_s is integrated with the plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import SimulationError
from ..scenario.plant import NoiseSpec
from ..scenario.simulation import SimulationSpec


def _std(value, size: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,) or not np.isfinite(arr).all() or np.any(arr < 0):
        raise SimulationError(
            f"noise {name} must be a non-negative scalar or {size} values, got {value!r}"
        )
    return arr


@dataclass(frozen=True)
class NoiseSample:
    """One draw of the measurement noise."""

    q: np.ndarray
    dq: np.ndarray
    lam: np.ndarray


class MeasurementNoise:
    """Gaussian measurement noise with per-channel standard deviations.

    Args:
        n: number of joints.
        m: number of constraints.
        q: std of the noise on q (scalar or n values), rad.
        dq: std on q̇ (scalar or n), rad/s.
        lam: std on λ (scalar or m), N.
        seed: seed of the generator (ignored when ``rng`` is given).

    The defaults are ``[plant.noise]``'s and ``simulation.seed``'s (:class:`~holoforce.
    scenario.plant.NoiseSpec`, :class:`~holoforce.scenario.simulation.SimulationSpec`).
        rng: a NumPy generator.
    """

    def __init__(
        self,
        n: int,
        m: int,
        q=NoiseSpec.q,
        dq=NoiseSpec.dq,
        lam=NoiseSpec.lam,
        seed: int | None = SimulationSpec.seed,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.n, self.m = int(n), int(m)
        self.q_std = _std(q, self.n, "q")
        self.dq_std = _std(dq, self.n, "dq")
        self.lam_std = _std(lam, self.m, "lam")
        self.rng = np.random.default_rng(seed) if rng is None else rng
        self._zero = NoiseSample(np.zeros(self.n), np.zeros(self.n), np.zeros(self.m))

    @property
    def is_zero(self) -> bool:
        return not (self.q_std.any() or self.dq_std.any() or self.lam_std.any())

    def zero(self) -> NoiseSample:
        """A sample with no noise."""
        return self._zero

    def sample(self) -> NoiseSample:
        """A new draw (the zero sample, drawing nothing, when every std is zero)."""
        if self.is_zero:
            return self._zero
        z = self.rng.standard_normal(2 * self.n + self.m)
        n = self.n
        return NoiseSample(
            q=self.q_std * z[:n], dq=self.dq_std * z[n : 2 * n], lam=self.lam_std * z[2 * n :]
        )


class ForceLowPass:
    """First-order force sensor λ̇_s = ω_c (λ − λ_s), ω_c = 2π · cutoff_hz."""

    def __init__(self, cutoff_hz: float) -> None:
        if not np.isfinite(cutoff_hz) or cutoff_hz <= 0:
            raise SimulationError(f"force low-pass cutoff must be > 0 Hz, got {cutoff_hz}")
        self.cutoff_hz = float(cutoff_hz)
        self.omega = 2.0 * np.pi * self.cutoff_hz

    def derivative(self, lam_filtered: np.ndarray, lam: np.ndarray) -> np.ndarray:
        return self.omega * (lam - lam_filtered)
