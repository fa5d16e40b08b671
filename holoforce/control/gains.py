"""Gains of the paper's law and its design inputs, validated (docs/theory.md#controller,
docs/example.md#gains).

A :class:`Gains` holds every constant of the law (9), (10), (11), (13), (5):

| field | symbol | kind | paper §4 |
|---|---|---|---|
| ``Lambda_m`` | Λm | (n−m)×(n−m), SPD | 10 |
| ``K`` | K | (n−m)×(n−m), SPD | 20 |
| ``Pm`` | Pm | (n−m)×(n−m), SPD | 5 |
| ``Lambda_f`` | Λf | m×m, SPD | 10 |
| ``Gamma`` | Γ | r×r, SPD (diagonal for the element-wise projection) | 0.5 I6 |
| ``kf`` | kf | > 0 | 20 |
| ``k_theta`` | kθ | > 0 | 5 |
| ``km`` | km | ≥ 0 (≥ sup d4) | 5 |
| ``gamma`` | γ | > 0 (1/γ = attenuation) | 2 |
| ``rho4`` | ρ4 | > 0 (4th block of P in (22)) | 5 |
| ``delta`` | δ | ≥ 0, bound on ‖ΔJ2‖ | not printed (0.1) |
| ``epsilon`` | ε | > 0, projection (11) | 0.5 |
| ``M`` | M_i | r, > 0 | not printed (docs/example.md#initial-state) |
| ``theta0`` | θ̂(0) | r, abs(θ̂_i(0)) < M_i | not printed (docs/example.md#initial-state) |
| ``ki_f`` | ki_f | > 0, integral force gain (``force_extension = "integral"``) | — (kf) |
| ``integral_limit`` | L | > 0, anti-windup bound of the force integral (N) | — (100) |
| ``kc`` | kc | > 0, gain of ``"composite"`` and ``"normal_adaptive"`` | — (5/λmax(Γ)) |

plus the design inputs ``k_bar`` (k̄ of (14)), ``d3_bar`` (d̄3 of (15)) and ``Q`` (criterion (6)),
and the gains ``Kp``, ``Kd``, ``ki`` of the computed-torque baseline (default Λm², 2Λm, kf).

Matrix gains accept a scalar s (meaning s·I), a vector (a diagonal) or a square matrix, so the
same table serves any n and m. Everything that can be checked without the sizes is checked at
construction; :meth:`Gains.resolve` checks the sizes against (n − m, m, r) and broadcasts.
Problems raise :class:`~holoforce.exceptions.GainError` naming the gain.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import GainError, format_choices

#: The reading of the paper's printed "= 5" (docs/example.md#gains, docs/reconstruction.md#item-1).
FIVE_READINGS = ("rho4", "delta")

#: Defaults of the force extensions' gains when unset (resolved by :meth:`Gains.resolve`):
#: ki_f = kf, integral_limit (N), and kc = COMPOSITE_RATE / λmax(Γ), so that kc Γ, the
#: composite update's largest rate, is 5 /s.
DEFAULT_INTEGRAL_LIMIT = 100.0
COMPOSITE_RATE = 5.0

#: δ used when the gains leave it unset under the default reading (docs/reconstruction.md#item-2).
DEFAULT_DELTA = 0.1

#: The parameter bounds and initial estimate for the paper's six parameters, not printed in the
#: paper (guessed: docs/reconstruction.md#item-2).
PAPER_BOUNDS = (4.3075, 1.05, 1.05, 3.15, 0.4, 1.0)
PAPER_THETA0 = (4.0, 1.0, 1.0, 3.0, 0.0, 0.0)

def _gain(default: Any, role: str, symbol: str, vector: bool = False) -> Any:
    """A matrix (or, with ``vector``, a per-parameter vector) field of :class:`Gains`: its
    default, its size role (``"n1"`` = n − m, ``"m"``, ``"r"``, ``"e"`` = 2(n − m) + 2m) and
    the paper's symbol."""
    return field(default=default, metadata={"role": role, "symbol": symbol, "vector": vector})


def gain_error(name: str, message: str) -> GainError:
    """A :class:`GainError` about gain ``name`` (its ``.key``)."""
    exc = GainError(message)
    exc.key = name
    return exc


def _scalar(default: float | None, rule: str, optional: bool = False) -> Any:
    """A scalar field of :class:`Gains`: its default and its rule (``"> 0"`` or ``">= 0"``);
    an ``optional`` one may be unset (``None``: chosen when the law is resolved)."""
    return field(default=default, metadata={"rule": rule, "optional": optional})


@contextlib.contextmanager
def _about(name: str):
    """A GainError raised inside is about gain ``name`` (its ``.key``): a scenario's error
    then names ``controller.gains.<name>``."""
    try:
        yield
    except GainError as exc:
        if getattr(exc, "key", None) is None:
            exc.key = name
        raise


def frozen(arr: np.ndarray) -> np.ndarray:
    """``arr`` made read only (a record's arrays are values, never changed in place)."""
    arr.flags.writeable = False
    return arr


_ROLE_NAMES = {"n1": "n − m", "m": "m", "r": "r", "e": "2(n − m) + 2m"}
_SYM_TOL = 1e-9


def _as_gain_array(value: Any, name: str, allow_empty: bool = False) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise GainError(
            f"gain {name} must be a number, a vector or a matrix, got {value!r}"
        ) from None
    if arr.ndim > 2 or (arr.ndim == 2 and arr.shape[0] != arr.shape[1]):
        raise GainError(
            f"gain {name} must be a scalar, a vector or a square matrix, got shape {arr.shape}"
        )
    if arr.size == 0 and not (allow_empty and arr.ndim == 1):
        raise GainError(f"gain {name} is empty")
    if not np.isfinite(arr).all():
        raise GainError(f"gain {name} contains NaN or infinity: {value!r}")
    return arr


def _as_matrix(arr: np.ndarray) -> np.ndarray:
    """A scalar as a 1×1 matrix, a vector as its diagonal matrix, a matrix as it is."""
    if arr.ndim == 0:
        return arr.reshape(1, 1)
    if arr.ndim == 1:
        return np.diag(arr)
    return arr


def _broadcast(arr: np.ndarray, size: int) -> np.ndarray:
    if arr.ndim == 0:
        return float(arr) * np.eye(size)
    if arr.ndim == 1:
        return np.diag(arr)
    return arr.copy()


def _gain_size(arr: np.ndarray) -> int | None:
    return None if arr.ndim == 0 else arr.shape[0]


def check_spd(A: np.ndarray, name: str, semidefinite: bool = False) -> None:
    """Raise :class:`GainError` unless A is symmetric positive (semi)definite."""
    scale = max(1.0, float(np.max(np.abs(A))))
    if not np.allclose(A, A.T, rtol=0.0, atol=_SYM_TOL * scale):
        raise GainError(f"gain {name} must be symmetric, got {np.array2string(A, precision=4)}")
    lmin = float(np.linalg.eigvalsh(0.5 * (A + A.T))[0])
    if semidefinite and lmin < -_SYM_TOL * scale:
        raise GainError(
            f"gain {name} must be positive semidefinite: its smallest eigenvalue is {lmin:.4g}"
        )
    if not semidefinite and lmin <= 0.0:
        raise GainError(
            f"gain {name} must be positive definite: its smallest eigenvalue is {lmin:.4g}"
        )


def _positive(value: Any, name: str, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise GainError(f"gain {name} must be a number, got {value!r}") from None
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        bound = "≥ 0" if allow_zero else "> 0"
        raise GainError(f"gain {name} must be finite and {bound}, got {value!r}")
    return x


@dataclass(frozen=True, eq=False)
class Gains:
    """The law's gains and design inputs (see the module docstring for the table).

    Defaults are the paper's docs/example.md#gains values (under the default reading of "= 5" as
    ρ4); δ, the
    bounds M and θ̂(0) default to ``None`` = chosen by the controller's options.
    """

    Lambda_m: Any = _gain(10.0, "n1", "Λm")
    K: Any = _gain(20.0, "n1", "K")
    Pm: Any = _gain(5.0, "n1", "Pm")
    Lambda_f: Any = _gain(10.0, "m", "Λf")
    Gamma: Any = _gain(0.5, "r", "Γ")
    kf: float = _scalar(20.0, "> 0")
    k_theta: float = _scalar(5.0, "> 0")
    km: float = _scalar(5.0, ">= 0")
    gamma: float = _scalar(2.0, "> 0")
    rho4: float = _scalar(5.0, "> 0")
    delta: float | None = _scalar(None, ">= 0", optional=True)
    epsilon: float = _scalar(0.5, "> 0")
    M: Any = _gain(None, "r", "M", vector=True)
    theta0: Any = _gain(None, "r", "θ̂(0)", vector=True)
    k_bar: float | None = _scalar(None, ">= 0", optional=True)
    d3_bar: float | None = _scalar(None, ">= 0", optional=True)
    Q: Any = _gain(None, "e", "Q")
    Kp: Any = _gain(None, "n1", "Kp")
    Kd: Any = _gain(None, "n1", "Kd")
    ki: float | None = _scalar(None, ">= 0", optional=True)
    ki_f: float | None = _scalar(None, "> 0", optional=True)
    integral_limit: float | None = _scalar(None, "> 0", optional=True)
    kc: float | None = _scalar(None, "> 0", optional=True)
    _sizes: tuple[int, int, int] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for name, role in _MATRIX_ROLES.items():
            with _about(name):
                self._check_matrix(name, role)
        for name in _VECTOR_ROLES:
            with _about(name):
                self._check_vector(name)
        for name, (rule, optional) in _SCALARS.items():
            value = getattr(self, name)
            if value is not None or not optional:
                with _about(name):
                    value = _positive(value, name, allow_zero=rule == ">= 0")
                object.__setattr__(self, name, value)
        with _about("M"):
            if self.M is not None and np.any(self.M <= 0):
                raise GainError(f"parameter bounds M_i must be > 0, got {self.M}")
        if self.M is not None and self.theta0 is not None:
            with _about("theta0"):
                if len(self.M) != len(self.theta0):
                    raise GainError(
                        f"M has {len(self.M)} entries but theta0 has {len(self.theta0)}: "
                        "both need one per parameter"
                    )
                self._check_theta0_inside(self.theta0, self.M)
        self._check_consistent_sizes()

    def _check_matrix(self, name: str, role: str) -> None:
        value = getattr(self, name)
        if value is None:
            return
        arr = _as_gain_array(value, name)
        if role == "e":  # Q of the criterion (6): semidefinite
            check_spd(_as_matrix(arr), name, semidefinite=True)
        elif role == "r" and arr.ndim == 0 and float(arr) == 0.0:
            raise GainError(
                f"gain {name} must be positive definite; Γ = 0 (no adaptation) is the "
                "'no_adaptation' controller kind"
            )
        else:
            check_spd(_as_matrix(arr), name)
        object.__setattr__(self, name, frozen(arr))

    def _check_vector(self, name: str) -> None:
        value = getattr(self, name)
        if value is None:
            return
        arr = _as_gain_array(value, name, allow_empty=True)
        if arr.ndim != 1:
            raise GainError(f"{name} must be a vector (one entry per parameter), got {value!r}")
        object.__setattr__(self, name, frozen(arr))

    @staticmethod
    def _check_theta0_inside(theta0: np.ndarray, M: np.ndarray) -> None:
        bad = np.flatnonzero(np.abs(theta0) >= M)
        if bad.size:
            i = int(bad[0])
            raise GainError(
                f"the initial estimate must satisfy |θ̂_i(0)| < M_i (eq. (10)); it does not for "
                f"i = {bad.tolist()} (e.g. θ̂_{i}(0) = {theta0[i]:g}, M_{i} = {M[i]:g})"
            )

    def _check_consistent_sizes(self) -> None:
        seen: dict[str, tuple[str, int]] = {}
        for name, role in {**_MATRIX_ROLES, **_VECTOR_ROLES}.items():
            arr = getattr(self, name)
            if arr is None or _gain_size(arr) is None:
                continue
            size = _gain_size(arr)
            if role in seen and seen[role][1] != size:
                other, osize = seen[role]
                raise GainError(
                    f"gains {other} and {name} must have the same size ({_ROLE_NAMES[role]}), "
                    f"got {osize} and {size}"
                )
            seen.setdefault(role, (name, size))

    # --- construction ---------------------------------------------------------------------

    @classmethod
    def field_names(cls) -> list[str]:
        """The keys accepted by :meth:`from_dict` (and a scenario's ``[controller.gains]``)."""
        return [f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")]

    def given_sizes(self) -> dict[str, int]:
        """The sizes the gains given as vectors or matrices fix, by role (``{"n1": 2, "m": 1}``;
        a scalar s·I fixes none). The gains of one role agree (checked at construction)."""
        found: dict[str, int] = {}
        for name, role in {**_MATRIX_ROLES, **_VECTOR_ROLES}.items():
            arr = getattr(self, name)
            if arr is not None and _gain_size(arr) is not None:
                found.setdefault(role, _gain_size(arr))
        return found

    @classmethod
    def size_roles(cls) -> dict[str, str]:
        """Each matrix gain's size role, as its field declares it: ``"n1"`` (n − m), ``"m"``,
        ``"r"`` or ``"e"`` (2(n − m) + 2m, Q of (6))."""
        return dict(_MATRIX_ROLES)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Gains:
        """Gains from a plain mapping (e.g. a TOML table); an unknown key lists the valid ones."""
        if isinstance(values, Gains):
            return values
        if not isinstance(values, Mapping):
            raise GainError(f"gains must be a table of named values, got {values!r}")
        valid = cls.field_names()
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise GainError(f"unknown gain(s) {unknown}; valid: {format_choices(valid)}")
        return cls(**dict(values))

    @classmethod
    def paper(cls, five_reading: str = "rho4") -> Gains:
        """The gains of the paper's §4 (docs/example.md#initial-state, docs/example.md#gains), for
        its six parameters.

        ``five_reading`` is what the printed "= 5" is: ``"rho4"`` (default; δ unprinted, 0.1)
        or ``"delta"`` (δ = 5; then the 4th block of P reads Λf − I, ρ4 = 1).
        """
        if five_reading not in FIVE_READINGS:
            raise GainError(
                f"unknown reading {five_reading!r} of the paper's '= 5'; valid: "
                f"{format_choices(FIVE_READINGS)}"
            )
        rho4, delta = (5.0, DEFAULT_DELTA) if five_reading == "rho4" else (1.0, 5.0)
        # Every other gain is the field's default: the paper's value.
        return cls(
            rho4=rho4, delta=delta, M=PAPER_BOUNDS, theta0=PAPER_THETA0, Q=1.0
        )

    def replace(self, **changes: Any) -> Gains:
        """A copy with some gains changed (validated again; sizes must be resolved again)."""
        return dataclasses.replace(self, _sizes=None, **changes)

    # --- sizes ------------------------------------------------------------------------------

    @property
    def sizes(self) -> tuple[int, int, int] | None:
        """(n − m, m, r) once :meth:`resolve` d, else ``None``."""
        return self._sizes

    def resolve(
        self,
        n1: int,
        m: int,
        r: int,
        *,
        delta: float | None = None,
        M: Any = None,
        theta0: Any = None,
        diagonal_gamma: bool = False,
    ) -> Gains:
        """These gains as full arrays for n − m = ``n1``, m and r parameters, size-checked.

        Scalars become s·I and vectors diagonals. ``delta``, ``M`` and ``theta0`` fill the
        gains that are unset (``None``); a set gain wins. With ``diagonal_gamma`` (the
        element-wise projection (11)) a non-diagonal Γ is refused.
        """
        sizes = {"n1": int(n1), "m": int(m), "r": int(r), "e": 2 * int(n1) + 2 * int(m)}
        values: dict[str, Any] = {}
        for name, role in _MATRIX_ROLES.items():
            arr = getattr(self, name)
            if arr is None:
                values[name] = None
                continue
            size = sizes[role]
            if arr.ndim > 0 and arr.shape[0] != size:
                raise gain_error(
                    name,
                    f"gain {name} ({_SYMBOLS[name]}) must be {size}×{size} "
                    f"({_ROLE_NAMES[role]} = {size} here), got size {arr.shape[0]}"
                )
            values[name] = _broadcast(arr, size) if size else None
        if diagonal_gamma and values["Gamma"] is not None:
            G = values["Gamma"]
            if np.any(G - np.diag(np.diag(G))):
                raise gain_error(
                    "Gamma",
                    "gain Gamma (Γ) must be diagonal for the element-wise projection (11); use "
                    "a diagonal Γ or projection='none'"
                )
        for name, default in (("theta0", theta0), ("M", M)):
            with _about(name):
                values[name] = self._resolve_vector(name, default, sizes["r"])
        with _about("M"):
            if np.any(values["M"] <= 0):
                raise GainError(f"parameter bounds M_i must be > 0, got {values['M']}")
        with _about("theta0"):
            self._check_theta0_inside(values["theta0"], values["M"])
        d = self.delta if self.delta is not None else delta
        values["delta"] = DEFAULT_DELTA if d is None else _positive(d, "delta", allow_zero=True)
        if values["Kp"] is None:
            values["Kp"] = values["Lambda_m"] @ values["Lambda_m"]
        if values["Kd"] is None:
            values["Kd"] = 2.0 * values["Lambda_m"]
        values["ki"] = self.kf if self.ki is None else self.ki
        values["ki_f"] = self.kf if self.ki_f is None else self.ki_f
        if self.integral_limit is None:
            values["integral_limit"] = DEFAULT_INTEGRAL_LIMIT
        if self.kc is None and values["Gamma"] is not None:
            values["kc"] = COMPOSITE_RATE / float(np.linalg.eigvalsh(values["Gamma"])[-1])
        # dataclasses.replace checks every value again and makes its arrays read only
        return dataclasses.replace(self, _sizes=(int(n1), int(m), int(r)), **values)

    def _resolve_vector(self, name: str, default: Any, r: int) -> np.ndarray:
        """M or θ̂(0) with one entry per parameter: the gain, else ``default``."""
        if r == 0:  # a law without parameters (the computed-torque baseline)
            return np.zeros(0)
        arr = getattr(self, name)
        if arr is None and default is not None:
            arr = _as_gain_array(default, name)
        if arr is None:
            raise GainError(f"{name} ({_SYMBOLS[name]}) is not set and has no default")
        if arr.ndim == 0:
            arr = np.full(r, float(arr))
        if arr.shape != (r,):
            raise GainError(
                f"{name} ({_SYMBOLS[name]}) must have one entry per parameter (r = {r}), "
                f"got {arr.shape[0]}"
            )
        return arr.astype(float)

    # --- views ------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Plain data (floats and nested lists), ``None`` entries dropped."""
        out: dict[str, Any] = {}
        for name in self.field_names():
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, np.ndarray):
                value = float(value) if value.ndim == 0 else value.tolist()
            out[name] = value
        return out

    def __eq__(self, other: object) -> bool:
        """Equal values (arrays compared by value) and the same resolved sizes."""
        if not isinstance(other, Gains):
            return NotImplemented
        return self.to_dict() == other.to_dict() and self._sizes == other._sizes

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        items = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items())
        return f"Gains({items})"


#: The matrix gains and their size roles, the per-parameter vectors, the scalar gains' rules
#: and the symbols, as the fields of :class:`Gains` declare them.
_FIELDS = [f for f in dataclasses.fields(Gains) if not f.name.startswith("_")]
_MATRIX_ROLES = {f.name: f.metadata["role"] for f in _FIELDS if "role" in f.metadata
                 and not f.metadata["vector"]}  # fmt: skip
_VECTOR_ROLES = {f.name: f.metadata["role"] for f in _FIELDS if f.metadata.get("vector")}
_SYMBOLS = {f.name: f.metadata["symbol"] for f in _FIELDS if "symbol" in f.metadata}
_SCALARS = {f.name: (f.metadata["rule"], f.metadata["optional"]) for f in _FIELDS
            if "rule" in f.metadata}  # fmt: skip
