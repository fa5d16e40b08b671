"""Friction of the true plant: joint friction and friction tangent to the constraint surface.

Both are terms of F in the plant (docs/theory.md#eq-3), M q̈ + C q̇ + F = τ + Aᵀλ, so a
positive value *resists* the motion. With sign(0) = 0 (docs/example.md#initial-state):

* joint friction (the paper's θ5, θ6 and its Stribeck term with ϑ1, ϑ2, docs/example.md#model), per
  joint i:

      f_i(q̇_i) = F_v,i q̇_i + F_c,i sign(q̇_i) + F_s,i sign(q̇_i) exp(−|q̇_i| / v_s,i);

* friction on the surface (the paper's ϑ3, ϑ4, docs/example.md#model): with ṗ = J_p q̇ the contact
  point's
  velocity and w its component along the surface tangent (or, for the paper's literal
  reading, along the normal), the surface pushes on the point with −(ϑ3 w/‖w‖ + ϑ4 w), so

      f_t(q, q̇) = J_pᵀ (ϑ3 w/‖w‖ + ϑ4 w),   w = P ṗ,   P = I − N⁺N (tangent) or N⁺N (normal).

  N (m×3) spans the surface normals in Cartesian space. It is recovered from the joint-space
  Jacobian as N = A J_p⁺, which is exact when φ depends on q through the point's position
  p(q) and J_p has full row rank within the robot's workspace (the paper's planar arm: N = e_x).
  For the paper, w = ẏ e_y (tangent) and f_t = J_qᵀ [0; ϑ3 sign ẏ + ϑ4 ẏ].

  With a boundary layer ε > 0 (``coulomb_band``) the Coulomb part is ϑ3 w / max(‖w‖, ε):
  exactly ϑ3 w/‖w‖ for ‖w‖ ≥ ε, viscous-like of gain ϑ3/ε inside (continuous in w).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg.lapack

from ..exceptions import SimulationError
from ..robot import Configuration
from ..scenario.fields import check_values
from ..scenario.plant import (
    FRICTION_MODELS,
    FrictionModel,
    FrictionSpec,
    SurfaceDirection,
    TangentialFrictionSpec,
)

_dgelss = scipy.linalg.lapack.dgelss

#: Directions accepted by :class:`TangentialFriction` (``plant.tangential_friction.direction``).
SURFACE_DIRECTIONS = tuple(SurfaceDirection)

__all__ = ["FRICTION_MODELS", "SURFACE_DIRECTIONS", "JointFriction", "TangentialFriction"]


def _per_joint(value, n: int, name: str) -> np.ndarray:
    """A coefficient (checked by the record's rule) as one value per joint."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise SimulationError(f"friction {name} must be a scalar or {n} values, got {value!r}")
    return arr


#: The keys of ``[plant.friction]``, the arguments of :class:`JointFriction`.
_FRICTION_KEYS = (
    "viscous", "coulomb", "stribeck_magnitude", "stribeck_velocity", "model", "stick_velocity"
)  # fmt: skip


class JointFriction:
    """Viscous, Coulomb and Stribeck joint friction f(q̇) (a term of F in eq. (3)).

    Args:
        n: number of joints.
        viscous: F_v (scalar or per joint), N·m·s/rad.
        coulomb: F_c (scalar or per joint), N·m.
        stribeck_magnitude: F_s, the paper's ϑ1 (scalar or per joint), N·m.
        stribeck_velocity: v_s, the paper's ϑ2 (> 0 where F_s ≠ 0), rad/s.
        model: ``"sign"`` (the law above at every q̇, the paper's) or ``"stick_slip"``
            (Karnopp: below ``stick_velocity`` the dry part becomes a stiction force, up to
            the break-away level F_c + F_s, that the plant solves for with the constraint;
            :mod:`holoforce.simulation.stiction`).
        stick_velocity: v_th (rad/s), the Karnopp band |q̇_i| < v_th.
    """

    def __init__(
        self,
        n: int,
        viscous=FrictionSpec.viscous,
        coulomb=FrictionSpec.coulomb,
        stribeck_magnitude=FrictionSpec.stribeck_magnitude,
        stribeck_velocity=FrictionSpec.stribeck_velocity,
        model: str = FrictionSpec.model,
        stick_velocity: float = FrictionSpec.stick_velocity,
    ) -> None:
        self.n = int(n)
        coefficients = {
            "viscous": viscous, "coulomb": coulomb, "stribeck_magnitude": stribeck_magnitude,
            "stribeck_velocity": stribeck_velocity,
        }  # fmt: skip
        values = {**coefficients, "model": model, "stick_velocity": stick_velocity}
        check_values(FrictionSpec, values, SimulationError, "friction")  # the record's rules
        self.model = FrictionModel(model)
        self.stick_velocity = float(stick_velocity)
        for name, value in coefficients.items():
            setattr(self, name, _per_joint(value, self.n, name))
        if np.any((self.stribeck_magnitude != 0) & (self.stribeck_velocity <= 0)):
            raise SimulationError(
                "friction stribeck_velocity must be > 0 where the magnitude is not 0"
            )
        vs = np.where(self.stribeck_velocity > 0, self.stribeck_velocity, 1.0)
        self._inv_vs = 1.0 / vs
        self._neg_inv_vs = -self._inv_vs
        self._has_stribeck = bool(np.any(self.stribeck_magnitude != 0))

    @classmethod
    def from_record(cls, record: FrictionSpec, n: int) -> JointFriction:
        """The friction of ``[plant.friction]`` for n joints."""
        return cls(n, **{k: getattr(record, k) for k in _FRICTION_KEYS})

    @property
    def record(self) -> FrictionSpec:
        """The resolved friction record: one value per joint (read-only arrays)."""
        values = {k: getattr(self, k) for k in _FRICTION_KEYS}
        for k in ("viscous", "coulomb", "stribeck_magnitude", "stribeck_velocity"):
            values[k] = values[k].copy()
            values[k].flags.writeable = False
        return FrictionSpec(**values)

    @property
    def has_stribeck(self) -> bool:
        """Whether some F_s ≠ 0 (the Stribeck term F_s sign q̇ exp(−|q̇|/v_s) is present)."""
        return self._has_stribeck

    @property
    def neg_inv_stribeck_velocity(self) -> np.ndarray:
        """−1/v_s (n,), the exponent's factor of the Stribeck term (−1 where v_s ≤ 0, whose
        F_s is 0); a copy."""
        return self._neg_inv_vs.copy()

    @property
    def is_zero(self) -> bool:
        """Whether every coefficient is zero."""
        return not (self.viscous.any() or self.coulomb.any() or self._has_stribeck)

    @property
    def breakaway(self) -> np.ndarray:
        """F_c + F_s (n,): the largest stiction torque (the dry law's limit at q̇ → 0)."""
        return self.coulomb + self.stribeck_magnitude

    def sticking(self, dq: np.ndarray) -> np.ndarray:
        """The joints in the Karnopp band |q̇_i| < v_th with dry friction (stick_slip only)."""
        if self.model != "stick_slip":
            return np.zeros(0, dtype=int)
        return np.flatnonzero((np.abs(dq) < self.stick_velocity) & (self.breakaway > 0))

    def torque(self, dq: np.ndarray) -> np.ndarray:
        """f(q̇) (n,): F_v q̇ + F_c sign q̇ + F_s sign q̇ exp(−|q̇|/v_s), with sign(0) = 0.

        With ``stick_slip`` the joints of :meth:`sticking` get the viscous term only: their
        dry friction is the stiction force the plant solves for.
        """
        sgn = np.sign(dq)
        if self.model == "stick_slip":
            sgn[self.sticking(dq)] = 0.0
        f = self.viscous * dq
        f += self.coulomb * sgn
        if self._has_stribeck:
            e = np.abs(dq)
            e *= self._neg_inv_vs  # −|q̇|/v_s
            np.exp(e, out=e)
            e *= self.stribeck_magnitude
            e *= sgn  # F_s sign(q̇) exp(−|q̇|/v_s): sign is ±1 or 0, so the order is exact
            f += e
        return f


class TangentialFriction:
    """Friction of the constraint surface on a robot frame (the paper's ϑ3, ϑ4 term).

    Args:
        frame: the contact frame (e.g. ``"ee"``).
        local_point: the contact point in that frame (default its origin), as in the
            constraint kinds: p = p_f + R_f o, J_p = J_v − [R_f o]× J_ω.
        coulomb: ϑ3 (N).
        viscous: ϑ4 (N·s/m).
        direction: ``"tangent"`` (along the surface: physical, the default) or ``"normal"``
            (the paper's literal vector order, "along x": docs/example.md#model,
            docs/reconstruction.md#item-6).
        normal: the surface's Cartesian normal when it is constant (a plane: m = 1); default
            ``None`` recovers N = A J_p⁺ at every call.
        coulomb_band: ε (m/s, ≥ 0), a boundary layer of the Coulomb part. With ε > 0,

                f_t = J_pᵀ (ϑ3 w / max(‖w‖, ε) + ϑ4 w),

            exactly ϑ3 w/‖w‖ for ‖w‖ ≥ ε and the viscous-like (ϑ3/ε) w inside the band:
            continuous in w, of bounded gain. ε = 0 (the default) is the discontinuous
            ϑ3 w/‖w‖ with w/‖w‖ = 0 at w = 0, bit for bit.

            Why: as the contact point comes to rest along the surface, ‖w‖ → 0 and the
            direction's gain ϑ3/‖w‖ grows without bound. On a tool of effective mass m the
            explicit step h sees the eigenvalue −(ϑ3/‖w‖)/m; once (ϑ3/‖w‖)·h/m exceeds RK4's
            real-axis stability limit (≈ 2.785) every step amplifies round-off, and two
            evaluations of the same run that differ by 1e-14 part (rfc/0008, "Agreement
            reached"). With the band the gain is at most ϑ3/ε: choose ε so that
            (ϑ3/ε)·h/m stays well inside the limit (ϑ3 = 0.5 N, ε = 1e-3 m/s, h = 5e-4 s,
            m ≈ 1 kg: 0.25).
    """

    def __init__(
        self,
        frame: str,
        coulomb: float = TangentialFrictionSpec.coulomb,
        viscous: float = TangentialFrictionSpec.viscous,
        direction: str = TangentialFrictionSpec.direction,
        local_point=None,
        normal=None,
        coulomb_band: float = TangentialFrictionSpec.coulomb_band,
    ) -> None:
        values = {
            "coulomb": coulomb, "viscous": viscous, "direction": direction,
            "coulomb_band": coulomb_band,
        }  # fmt: skip
        check_values(TangentialFrictionSpec, values, SimulationError, "surface friction")
        self.coulomb, self.viscous = float(coulomb), float(viscous)
        self.coulomb_band = float(coulomb_band)
        if not isinstance(frame, str) or not frame:
            raise SimulationError(f"surface friction needs a frame name, got {frame!r}")
        self.frame = frame
        lp = np.zeros(3) if local_point is None else np.asarray(local_point, dtype=float)
        if lp.shape != (3,) or not np.isfinite(lp).all():
            raise SimulationError(
                f"surface friction local_point must be 3 numbers, got {local_point!r}"
            )
        self.local_point = lp
        self._has_offset = bool(np.any(lp))
        self.normal = None
        if normal is not None:
            nrm = np.asarray(normal, dtype=float)
            norm = float(np.linalg.norm(nrm)) if nrm.shape == (3,) else 0.0
            if not (np.isfinite(norm) and norm > 0):
                raise SimulationError(
                    f"surface friction normal must be 3 numbers, not all zero, got {normal!r}"
                )
            self.normal = nrm / norm
        self.direction = SurfaceDirection(direction)

    @property
    def has_offset(self) -> bool:
        """Whether the contact point is offset from the frame's origin (local_point ≠ 0)."""
        return self._has_offset

    @property
    def is_zero(self) -> bool:
        return self.coulomb == 0.0 and self.viscous == 0.0

    def point_jacobian(self, config: Configuration) -> np.ndarray:
        """J_p (3×n) of the contact point."""
        Jf = config.frame_jacobian(self.frame)
        if not self._has_offset:
            return Jf[:3]
        r0, r1, r2 = config.frame_rotation(self.frame).dot(self.local_point).tolist()
        # J_v − [r]× J_ω: [r]× J_ω = r × (columns of J_ω)
        skew = np.array([[0.0, -r2, r1], [r2, 0.0, -r0], [-r1, r0, 0.0]])
        return Jf[:3] - skew.dot(Jf[3:])

    def sliding_velocity(
        self, config: Configuration, A: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(w, J_p): the frame's velocity component along the chosen direction, and J_p (3×n)."""
        Jp = self.point_jacobian(config)
        pdot = Jp.dot(config.dq)
        pn = self._normal_part(pdot, Jp, A)
        w = pn if self.direction == "normal" else pdot - pn
        return w, Jp

    def _normal_part(self, pdot: np.ndarray, Jp: np.ndarray, A: np.ndarray) -> np.ndarray:
        """The projection of ṗ onto the span of the surface normals."""
        if self.normal is not None:
            return self.normal * self.normal.dot(pdot)
        N = cartesian_normals(Jp, A)
        if N.shape[0] > 1:
            return np.linalg.pinv(N) @ (N @ pdot)
        norm2 = float(N[0] @ N[0])
        return N[0] * (float(N[0] @ pdot) / norm2) if norm2 > 0 else np.zeros(3)

    def torque(self, config: Configuration, A: np.ndarray) -> np.ndarray:
        """f_t = J_pᵀ (ϑ3 w / max(‖w‖, ε) + ϑ4 w) (n,); with ε = 0, w/‖w‖ = 0 at w = 0."""
        w, Jp = self.sliding_velocity(config, A)
        norm = math.sqrt(w.dot(w))
        band = self.coulomb_band
        denom = norm if norm > band else band  # max(‖w‖, ε); ‖w‖ itself when ε = 0
        gain = self.viscous + (self.coulomb / denom if denom > 0.0 else 0.0)
        return Jp.T.dot(gain * w)


def cartesian_normals(Jp: np.ndarray, A: np.ndarray) -> np.ndarray:
    """N (m×3), the minimum-norm solution of N J_p = A, i.e. N = A J_p⁺ (LAPACK ``dgelss``).

    When φ depends on q through the point's position p(q), A = (∂φ/∂p) J_p and N = ∂φ/∂p
    restricted to the span of J_p: the surface normals seen by the point.
    """
    n = Jp.shape[1]
    m = A.shape[0]
    rows = max(n, 3)
    b = np.zeros((rows, m))
    b[:n] = A.T
    _, x, _, _, _, info = _dgelss(Jp.T, b, cond=1e-12)
    if info != 0:  # pragma: no cover - SVD failure
        return A @ np.linalg.pinv(Jp)
    return x[:3].T
