"""A mesh of a surface h(p, t) = 0 near a path: marching cubes of h on a grid (the 3-D view).

For a constraint written as a function of the contact point (an expression φ = h(p, t) with
m = 1) the view draws the surface itself, not a cloud of sampled points: h is evaluated on a
regular grid over the box of the path (padded), and scikit-image's
:func:`skimage.measure.marching_cubes` extracts the triangles of its zero level set. The mesh is
in world coordinates (metres).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .geometry import SurfaceGeometry

#: Grid points per axis of the box.
RESOLUTION = 40
#: Padding of the box around the path: at least this (m), or a quarter of its largest side.
MIN_PAD = 0.05


def level_set_mesh(
    h: Callable[[np.ndarray], np.ndarray],
    points: np.ndarray,
    *,
    resolution: int = RESOLUTION,
    pad: float | None = None,
) -> SurfaceGeometry | None:
    """The ``"mesh"`` of h = 0 in the padded box of ``points`` (k×3), or ``None`` if h keeps
    one sign there.

    Args:
        h: P (N×3 world points) ↦ h(P) (N,), vectorised.
        points: the path the surface is drawn around (k×3).
        resolution: grid points per axis (≥ 3).
        pad: the box's padding (m); default max(MIN_PAD, a quarter of the path's largest side).
    """
    from skimage.measure import marching_cubes  # the view's dependency only

    points = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = points.min(axis=0), points.max(axis=0)
    if pad is None:
        pad = max(MIN_PAD, 0.25 * float(np.max(hi - lo)))
    lo, hi = lo - pad, hi + pad
    res = max(int(resolution), 3)
    axes = [np.linspace(lo[i], hi[i], res) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    values = np.asarray(h(grid), dtype=float).reshape(res, res, res)
    finite = np.isfinite(values)
    if not finite.any():
        return None
    values = np.where(finite, values, np.nanmax(np.abs(values[finite])) + 1.0)
    if not (values.min() < 0.0 < values.max()):
        return None
    spacing = tuple((hi - lo) / (res - 1))
    verts, faces, _, _ = marching_cubes(values, 0.0, spacing=spacing)
    verts = verts + lo
    return SurfaceGeometry("mesh", verts.mean(axis=0), points=verts, faces=faces)
