"""Small input checks shared by the whole package: shapes and finiteness, with clear errors."""

from __future__ import annotations

import numpy as np

from ..exceptions import DimensionError, NonFiniteError


def as_vector(x, size: int, name: str) -> np.ndarray:
    """Return ``x`` as a finite float vector of length ``size`` or raise a specific error."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        raise DimensionError(f"{name} must have shape ({size},), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name} contains NaN or infinity: {arr}")
    return arr


def as_matrix(x, shape: tuple[int, int], name: str) -> np.ndarray:
    """Return ``x`` as a finite float matrix of the given shape or raise a specific error."""
    arr = np.asarray(x, dtype=float)
    if arr.shape != shape:
        raise DimensionError(f"{name} must have shape {shape}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name} contains NaN or infinity")
    return arr


def as_time(t, name: str = "t") -> float:
    """Return ``t`` as a finite float or raise :class:`NonFiniteError`."""
    value = float(t)
    if not np.isfinite(value):
        raise NonFiniteError(f"{name} must be finite, got {t!r}")
    return value
