"""Linear-in-parameters (Slotine–Li) regressors: Property 4 of the paper.

A parameterisation is a pair (Y, θ) such that, for every state and every intermediate
velocity ``u`` and its derivative ``u̇``,

    Y(q, q̇, u, u̇) θ = M(q) u̇ + C(q, q̇) u + g(q) + f(q̇),

with ``C`` in Christoffel form (so ``C(q, a) b = C(q, b) a``) and ``f`` the joint friction
``f(q̇) = F_v q̇ + F_c sign(q̇)``. With a Coulomb band ε > 0 (``coulomb_band``, rad/s) the
Coulomb columns are the saturation sat(q̇/ε) = clip(q̇/ε, −1, 1) instead of sign(q̇): Y is
then continuous in q̇, and f's Coulomb term is F_c sat(q̇/ε) (equal to F_c sign(q̇) for
|q̇| ≥ ε; ε = 0, the default, is the paper's sign). Three kinds are provided:

* :class:`StandardParameterization`: Pinocchio's ten inertial parameters per body, plus
  optional friction and armature columns;
* :class:`BaseParameterization`: the base (identifiable) parameters of any other one, by
  pivoted QR on regressors stacked at random states;
* :class:`CustomParameterization`: a user function for Y with its θ (e.g. the paper's
  six-parameter regressor, :mod:`holoforce.models.paper_two_link`).
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
import scipy.linalg

from ..exceptions import DimensionError, NonFiniteError, ParameterizationError, format_choices
from .validation import as_vector

if TYPE_CHECKING:
    from .robot import Robot

#: Pinocchio's order of one body's standard parameters (``Inertia.toDynamicParameters``):
#: mass, first moments m·c, and the inertia about the joint frame's origin, I = I_C + m S(c)ᵀS(c).
INERTIAL_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

#: Friction models accepted by :class:`StandardParameterization`.
FRICTION_MODELS = ("joint", "shared", "none")


def check_coulomb_band(value) -> float:
    """The Coulomb band ε (rad/s) as a float: a finite number ≥ 0 (0 keeps sign(q̇)).

    Raises:
        ParameterizationError: not a number (a bool included), negative, NaN or infinite.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterizationError(f"coulomb_band must be a number >= 0 (rad/s), got {value!r}")
    band = float(value)
    if not (math.isfinite(band) and band >= 0.0):
        raise ParameterizationError(
            f"coulomb_band must be a finite number >= 0 (rad/s), got {band}"
        )
    return band


def coulomb_columns(dq: np.ndarray, band: float, out: np.ndarray | None = None) -> np.ndarray:
    """The Coulomb columns' entries: sign(q̇) for ε = 0, sat(q̇/ε) = clip(q̇/ε, −1, 1) for ε > 0.

    Division and clip only (no tanh), so that the compiled core's mirror agrees to the bit;
    sign(0) = sat(0) = 0. ``out`` (a view, e.g. the regressor's diagonal) receives them. The
    band is :func:`coulomb_column` on each Python float of q̇: for a few joints it is faster
    than ``np.clip``'s wrapper (and gives the same values).
    """
    if band > 0.0:
        values = [coulomb_column(x, band) for x in dq.tolist()]
        if out is None:
            return np.array(values)
        out[...] = values
        return out
    return np.sign(dq, out=out)


def coulomb_column(dq: float, band: float) -> float:
    """:func:`coulomb_columns` of one float (the paper's 2×6 regressor builds its rows of them)."""
    if band > 0.0:
        x = dq / band
        return -1.0 if x < -1.0 else 1.0 if x > 1.0 else x
    return float(dq > 0.0) - float(dq < 0.0)


_RNEA_REGRESSOR = pin.computeJointTorqueRegressor
_F64 = np.dtype(np.float64)
_concatenate = np.concatenate


def check_state(
    nq: int, nv: int, q, dq, u, du
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate ``(q, q̇, u, u̇)``: finite float vectors of sizes (nq, nv, nv, nv).

    Float64 arrays of the right shapes pass with attribute checks and one finiteness test,
    on the sum of their entries (a NaN or an infinity makes it non-finite, without a
    floating-point warning; ``tolist`` + ``sum`` beats NumPy reductions on vectors this
    small). Anything else, and any failure, goes through
    :func:`holoforce.robot.validation.as_vector`, which raises :class:`DimensionError` or
    :class:`NonFiniteError` naming the argument (a mere overflow of the sum passes).
    """
    if (
        type(q) is np.ndarray and type(dq) is np.ndarray
        and type(u) is np.ndarray and type(du) is np.ndarray
        and q.dtype is _F64 and dq.dtype is _F64 and u.dtype is _F64 and du.dtype is _F64
        and q.shape == (nq,) and dq.shape == (nv,) and u.shape == (nv,) and du.shape == (nv,)
    ):  # fmt: skip
        if math.isfinite(sum(q.tolist()) + sum(dq.tolist()) + sum(u.tolist()) + sum(du.tolist())):
            return q, dq, u, du
        for x, size, name in ((q, nq, "q"), (dq, nv, "dq"), (u, nv, "u"), (du, nv, "du")):
            as_vector(x, size, name)
        return q, dq, u, du
    return (as_vector(q, nq, "q"), as_vector(dq, nv, "dq"), as_vector(u, nv, "u"),
            as_vector(du, nv, "du"))  # fmt: skip


class Parameterization(ABC):
    """A regressor Y(q, q̇, u, u̇) (nv×r) with its parameter vector θ (r,): Property 4.

    Subclasses set :attr:`nq`, :attr:`nv` and :attr:`names` and implement :meth:`regressor`
    and :meth:`parameters`.
    """

    nq: int
    nv: int
    names: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number r of parameters."""
        return len(self.names)

    @abstractmethod
    def regressor(self, q, dq, u, du) -> np.ndarray:
        """Y(q, q̇, u, u̇) (nv×r) with Y θ = M(q) u̇ + C(q, q̇) u + g(q) + f(q̇)."""

    @abstractmethod
    def parameters(self) -> np.ndarray:
        """The parameter vector θ (r,) of the model this parameterisation describes."""

    def sample_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A random configuration for sampling regressors (uniform in [−π, π]^nq)."""
        return rng.uniform(-np.pi, np.pi, self.nq)

    def sample_state(
        self, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A random ``(q, q̇, u, u̇)``: q from :meth:`sample_configuration`, the rest N(0, 1)."""
        q = self.sample_configuration(rng)
        dq, u, du = rng.standard_normal((3, self.nv))
        return q, dq, u, du

    def __repr__(self) -> str:
        return f"{type(self).__name__}(nq={self.nq}, nv={self.nv}, size={self.size})"


def _returns_buffer(model: pin.Model, data: pin.Data) -> bool:
    """Whether ``computeJointTorqueRegressor`` hands back data's buffer instead of a copy."""
    q, v = pin.neutral(model), np.zeros(model.nv)
    first = _RNEA_REGRESSOR(model, data, q, v, v)
    return bool(np.shares_memory(first, _RNEA_REGRESSOR(model, data, q, v, v)))


def _dof_names(model: pin.Model) -> list[str]:
    """One name per velocity coordinate: the joint's name, indexed if the joint has nv > 1."""
    names = []
    for jid in range(1, model.njoints):
        joint, nv = model.names[jid], model.joints[jid].nv
        names.extend([joint] if nv == 1 else [f"{joint}[{k}]" for k in range(nv)])
    return names


class StandardParameterization(Parameterization):
    """Pinocchio's standard parameters: ten per body, plus friction and armature columns.

    Columns, in order: ``10·nb`` inertial parameters (for each joint's body, ``[m, m c_x,
    m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`` in the joint frame, from
    ``model.inertias[1:]``), then viscous friction (q̇), Coulomb friction (sign q̇, or
    sat(q̇/ε) = clip(q̇/ε, −1, 1) with a band ε = ``coulomb_band`` > 0) and armature (u̇ on
    the diagonal). The parameter values come from ``model.damping`` (F_v),
    ``model.friction`` (F_c) and ``model.armature``.

    The Coriolis term uses the polarisation of the quadratic RNEA term. Write Pinocchio's
    joint-torque regressor as ``R_g(q, v, a) = A(q)[a] + Q(q)[v, v] + G_g(q)`` (G linear in the
    gravity g) and ``B`` for the symmetric bilinear form of ``Q``, ``B(q̇, u) θ = C(q, q̇) u``.
    The usual form

        Y = ¼[R_g(q, q̇+u, 2u̇) − R_g(q, q̇−u, −2u̇)] + R_g(q, 0, 0)

    needs three calls. Here a copy of the model with gravity 2g gives the same Y with two:

        Y = R_2g(q, (q̇+u)/2, u̇) − R_g(q, (q̇−u)/2, 0),

    since ``Q((q̇+u)/2) − Q((q̇−u)/2) = B(q̇, u)`` and ``G_2g − G_g = G_g``. The gravity is read
    from ``robot.model`` at construction.

    Args:
        robot: the robot whose model is parameterised. :meth:`parameters` reads
            ``robot.model`` when called; the regressor uses a private ``pin.Data`` (so
            :class:`Configuration` caches stay valid) and the model's kinematics and gravity
            as they are at construction.
        friction: ``"joint"`` (one F_v and one F_c per joint), ``"shared"`` (one F_v and one
            F_c for all joints) or ``"none"``.
        armature: add one armature column per joint (``diag(u̇)``). Without it, a model with
            nonzero ``model.armature`` has ``Y θ = M u̇ + … − armature·u̇``.
        coulomb_band: ε (rad/s, ≥ 0) of the Coulomb columns: 0 (default) gives sign(q̇ᵢ), ε > 0
            the boundary layer sat(q̇ᵢ/ε), linear for |q̇ᵢ| < ε, so that a joint at rest
            (q̇ᵢ at round-off, e.g. held by a plant's stiction) does not flip its column
            between −1 and 1. Then ``Y θ = M u̇ + C u + g + F_v q̇ + F_c sat(q̇/ε)``.
    """

    def __init__(
        self,
        robot: Robot,
        friction: str = "joint",
        armature: bool = False,
        coulomb_band: float = 0.0,
    ) -> None:
        if friction not in FRICTION_MODELS:
            raise ParameterizationError(
                f"unknown friction model {friction!r}; valid: {format_choices(FRICTION_MODELS)}"
            )
        self.coulomb_band = check_coulomb_band(coulomb_band)
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.friction = friction
        self.armature = bool(armature)
        self.nq, self.nv = robot.nq, robot.nv
        n_bodies = self.model.njoints - 1
        self.n_inertial = 10 * n_bodies
        n_fric = {"joint": self.nv, "shared": 1, "none": 0}[friction]
        self._viscous_start = self.n_inertial
        self._coulomb_start = self.n_inertial + n_fric
        self._armature_start = self.n_inertial + 2 * n_fric
        r = self._armature_start + (self.nv if self.armature else 0)
        self.names = self._make_names(n_fric > 0)
        assert len(self.names) == r
        self._model_2g = pin.Model(self.model)
        self._model_2g.gravity = pin.Motion(2.0 * self.model.gravity.vector)
        self._w1 = np.empty(self.nv)
        self._w2 = np.empty(self.nv)
        self._zero = np.zeros(self.nv)
        self._returns_buffer = _returns_buffer(self.model, self.data)
        # Views into the flattened block of the extra columns (nv × e, e = r − 10nb, appended
        # to the inertial columns): column c of row i is at index i·e + c, so a diagonal block
        # starting at column c is the slice c : c + nv(e+1) : e+1 and a shared column c :: e.
        e = r - self.n_inertial
        step = e + 1 if friction == "joint" else e
        self._viscous = self._coulomb = self._armature = None
        if n_fric:
            self._viscous = slice(0, self.nv * step, step)
            self._coulomb = slice(n_fric, n_fric + self.nv * step, step)
        if self.armature:
            start = 2 * n_fric
            self._armature = slice(start, start + self.nv * (e + 1), e + 1)
        self._shape = (self.nv, r)
        self._extra_columns = e > 0
        self._extra_template = np.zeros((self.nv, e))

    def _make_names(self, with_friction: bool) -> tuple[str, ...]:
        names = [
            f"{self.model.names[j]}.{p}"
            for j in range(1, self.model.njoints)
            for p in INERTIAL_NAMES
        ]
        dofs = _dof_names(self.model)
        if self.friction == "joint":
            names += [f"{d}.fv" for d in dofs] + [f"{d}.fc" for d in dofs]
        elif with_friction:
            names += ["fv", "fc"]
        if self.armature:
            names += [f"{d}.armature" for d in dofs]
        return tuple(names)

    def regressor(self, q, dq, u, du) -> np.ndarray:
        """Y(q, q̇, u, u̇) (nv×r): Y θ = M(q) u̇ + C(q, q̇) u + g(q) + F_v q̇ + F_c sign(q̇)
        (F_c sat(q̇/ε) with a Coulomb band ε > 0)."""
        nq, nv = self.nq, self.nv
        if (
            type(q) is np.ndarray and type(dq) is np.ndarray
            and type(u) is np.ndarray and type(du) is np.ndarray
            and q.dtype is _F64 and dq.dtype is _F64 and u.dtype is _F64 and du.dtype is _F64
            and q.shape == (nq,) and dq.shape == (nv,) and u.shape == (nv,) and du.shape == (nv,)
        ) and math.isfinite(
            sum(q.tolist()) + sum(dq.tolist()) + sum(u.tolist()) + sum(du.tolist())
        ):  # fmt: skip
            return self.regressor_unchecked(q, dq, u, du)  # check_state's fast path, inlined
        return self.regressor_unchecked(*check_state(nq, nv, q, dq, u, du))

    def regressor_unchecked(
        self, q: np.ndarray, dq: np.ndarray, u: np.ndarray, du: np.ndarray
    ) -> np.ndarray:
        """:meth:`regressor` without checks: float64 vectors of the right sizes only."""
        w1 = dq + u
        w1 *= 0.5  # (q̇ + u)/2
        first = _RNEA_REGRESSOR(self._model_2g, self.data, q, w1, du)
        if self._returns_buffer:  # pragma: no cover - Pinocchio returns fresh arrays
            first = first.copy()
        first -= _RNEA_REGRESSOR(self.model, self.data, q, dq - w1, self._zero)  # (q̇ − u)/2
        if not self._extra_columns:
            return first
        extra = self._extra_template.copy()  # friction and armature columns (nv × (r − 10nb))
        flat = extra.reshape(-1)
        if self._viscous is not None:
            flat[self._viscous] = dq
            coulomb_columns(dq, self.coulomb_band, out=flat[self._coulomb])
        if self._armature is not None:
            flat[self._armature] = du
        return _concatenate((first, extra), axis=1)

    def parameters(self) -> np.ndarray:
        """θ (r,) from the model: inertias, ``damping`` (F_v), ``friction`` (F_c), armature.

        With ``friction="shared"`` the model's joints must share one F_v and one F_c, else
        :class:`ParameterizationError`.
        """
        model = self.model
        parts = [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
        viscous, coulomb = np.array(model.damping, float), np.array(model.friction, float)
        if self.friction == "joint":
            parts += [viscous, coulomb]
        elif self.friction == "shared":
            for label, values in (("damping", viscous), ("friction", coulomb)):
                if np.ptp(values) != 0.0:
                    raise ParameterizationError(
                        f"friction='shared' needs equal joint {label} in robot "
                        f"{self.robot.name!r}, got {values}; use friction='joint'"
                    )
            parts += [viscous[:1], coulomb[:1]]
        if self.armature:
            parts.append(np.array(model.armature, float))
        return np.concatenate(parts)

    def sample_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A random configuration within the robot's joint limits."""
        return self.robot.random_configuration(rng)


class BaseParameterization(Parameterization):
    """Base (identifiable) parameters of another parameterisation (Gautier–Khalil).

    Regressors at ``n_samples`` random states are stacked into W (N·nv × r). Pivoted QR,
    ``W P = Q R``, gives the numerical rank b (diagonal entries of R above ``tol``) and the
    independent columns ``idx_1 = P[:b]``; the others, ``idx_2``, satisfy
    ``W[:, idx_2] = W[:, idx_1] β`` with ``β = R₁₁⁻¹ R₁₂``. Then

        Y_b = Y[:, idx_1],   θ_b = θ₁ + β θ₂,   Y_b θ_b = Y θ.

    Args:
        standard: the parameterisation to reduce (any :class:`Parameterization`).
        n_samples: number of random states (default: enough for 10 rows per parameter).
        seed: seed of the sampling when ``rng`` is not given.
        rng: a NumPy generator for the sampling.
        tol: rank threshold on ``|R_ii|`` (default ``max(W.shape)·eps·|R₀₀|·10³``).

    Attributes:
        independent: indices idx_1 of the base columns in ``standard`` (increasing).
        dependent: indices idx_2 of the other columns.
        beta: the b × (r−b) matrix β, entries below ``tol``-relative round-off set to zero.
    """

    def __init__(
        self,
        standard: Parameterization,
        n_samples: int | None = None,
        seed: int = 0,
        rng: np.random.Generator | None = None,
        tol: float | None = None,
    ) -> None:
        if n_samples is None:
            n_samples = max(20, math.ceil(10 * standard.size / standard.nv))
        if n_samples < 1:
            raise ParameterizationError(f"n_samples must be at least 1, got {n_samples}")
        rng = np.random.default_rng(seed) if rng is None else rng
        self.standard = standard
        self.nq, self.nv = standard.nq, standard.nv
        W = np.vstack([standard.regressor(*standard.sample_state(rng)) for _ in range(n_samples)])
        _, R, perm = scipy.linalg.qr(W, mode="economic", pivoting=True)
        diag = np.abs(np.diag(R))
        if tol is None:
            tol = max(W.shape) * np.finfo(float).eps * 1e3 * (diag[0] if diag.size else 0.0)
        rank = int(np.sum(diag > tol))
        if rank == 0:
            raise ParameterizationError("the regressor is zero at every sampled state")
        beta = scipy.linalg.solve_triangular(R[:rank, :rank], R[:rank, rank:])
        beta[np.abs(beta) < 1e-10] = 0.0
        order = np.argsort(perm[:rank])
        self.independent = perm[:rank][order]
        self.dependent = np.sort(perm[rank:])
        self.beta = beta[order][:, np.argsort(perm[rank:])]
        self.rank_tolerance = float(tol)
        self.names = tuple(standard.names[i] for i in self.independent)

    def to_base(self, theta) -> np.ndarray:
        """θ_b = θ₁ + β θ₂ from a full parameter vector θ of ``standard``."""
        theta = as_vector(theta, self.standard.size, "theta")
        return theta[self.independent] + self.beta @ theta[self.dependent]

    def regressor(self, q, dq, u, du) -> np.ndarray:
        """Y_b(q, q̇, u, u̇) = Y[:, idx_1] (nv×b)."""
        return self.standard.regressor(q, dq, u, du)[:, self.independent]

    def regressor_unchecked(self, q, dq, u, du) -> np.ndarray:
        """:meth:`regressor` without checks when ``standard`` has an unchecked path."""
        full = getattr(self.standard, "regressor_unchecked", self.standard.regressor)
        return full(q, dq, u, du).take(self.independent, axis=1)

    def parameters(self) -> np.ndarray:
        """θ_b of the model: :meth:`to_base` of ``standard.parameters()``."""
        return self.to_base(self.standard.parameters())

    def expressions(self, digits: int = 6) -> list[str]:
        """Each base parameter as a combination of standard ones, e.g. ``"a.Izz + 0.25*b.m"``."""
        out = []
        for k, i in enumerate(self.independent):
            terms = [self.standard.names[i]]
            for coef, j in zip(self.beta[k], self.dependent, strict=True):
                if coef != 0.0:
                    terms.append(f"{round(float(coef), digits):+g}*{self.standard.names[j]}")
            out.append(" ".join(terms))
        return out

    def sample_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """Delegates to ``standard``."""
        return self.standard.sample_configuration(rng)


class CustomParameterization(Parameterization):
    """A user-supplied regressor ``regressor_fn(q, q̇, u, u̇) -> Y`` with its θ.

    At construction ``regressor_fn`` is called once at a fixed pseudo-random state; its
    result must be a finite nv×r array with r = len(θ) = len(names).

    Args:
        regressor_fn: the function Y(q, q̇, u, u̇).
        theta: the parameter vector θ (r,).
        names: one name per parameter (default ``theta1 … thetar``).
        nv: size of q̇, u, u̇ and of Y's rows.
        nq: size of q (default nv).
    """

    def __init__(
        self,
        regressor_fn: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        theta,
        names: Sequence[str] | None = None,
        *,
        nv: int,
        nq: int | None = None,
    ) -> None:
        if not callable(regressor_fn):
            raise ParameterizationError(f"regressor_fn must be callable, got {regressor_fn!r}")
        theta = np.array(theta, dtype=float)
        if theta.ndim != 1 or theta.size == 0:
            raise DimensionError(f"theta must be a non-empty vector, got shape {theta.shape}")
        if not np.isfinite(theta).all():
            raise NonFiniteError(f"theta contains NaN or infinity: {theta}")
        names = (
            tuple(names) if names is not None else tuple(f"theta{k + 1}" for k in range(theta.size))
        )
        if len(names) != theta.size:
            raise DimensionError(f"{len(names)} names for {theta.size} parameters")
        if len(set(names)) != len(names):
            raise ParameterizationError(f"parameter names are not unique: {names}")
        self.nv = int(nv)
        self.nq = self.nv if nq is None else int(nq)
        self.names = names
        self._fn = regressor_fn
        self._theta = theta
        state = self.sample_state(np.random.default_rng(0))
        Y = np.asarray(regressor_fn(*state), dtype=float)
        if Y.shape != (self.nv, theta.size):
            raise DimensionError(
                f"regressor_fn returned shape {Y.shape}, expected (nv, r) = "
                f"({self.nv}, {theta.size})"
            )
        if not np.isfinite(Y).all():
            raise NonFiniteError("regressor_fn returned NaN or infinity at a test state")

    def regressor(self, q, dq, u, du) -> np.ndarray:
        """The user's Y(q, q̇, u, u̇) at checked inputs."""
        q, dq, u, du = check_state(self.nq, self.nv, q, dq, u, du)
        return np.asarray(self._fn(q, dq, u, du), dtype=float)

    def parameters(self) -> np.ndarray:
        """A copy of the θ given at construction."""
        return self._theta.copy()
