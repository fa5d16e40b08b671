"""The paper's two-link arm with its tip on an ellipse, every derivative by hand (kind "python").

examples/paper_ellipse_python.toml names this file's :func:`ellipse` as its constraint factory::

    [constraint]
    kind = "python"
    factory = "paper_ellipse.py:ellipse"     # relative to the scenario file
    [constraint.params]                      # ellipse(robot, **params)
    center = [0.3, 0.2]
    ...

examples/paper_ellipse.toml writes the same ellipse as one line of φ (kind = "expression") and
lets holoforce derive the rest; this file is the route for a φ that is no expression, and the
independent check of the expression kind (tests/test_expression.py holds the two to 1e-12 in A
and 1e-10 in the drift).

The tip p = (x, z) of the arm (frame "ee"; the arm moves in the world x–z plane) stays on the
ellipse ((x − c_x)/a)² + ((z − c_z)/b)² = 1. With u = p − c, W = diag(1/a², 0, 1/b²) and
ρ(p) = √(uᵀ W u) (ρ = 1 on the ellipse), the constraint is scaled to be a distance near it,

    φ(q) = s (ρ(p(q)) − 1),  s = √(ab),      G = ∂φ/∂p = s W u / ρ,
    A = G J_p,   Ȧ = G J̇_p + ṗᵀ H J_p,   drift = G J̇_p q̇ + ṗᵀ H ṗ,
    H = ∂²φ/∂p² = s (W/ρ − (W u)(W u)ᵀ/ρ³),

so λ is close to the normal force in newtons. Every derivative is exact (Pinocchio's frame
Jacobian and its time derivative): no finite differences in the control loop. The true
ellipse has its own centre and semi-axes and lives on the plant's robot (``true_robot``).
The constraint names its contact frame, so the 3-D view draws the tip's path and the forces;
it draws no surface of its own, so the view samples φ = 0 near the path.
"""

from __future__ import annotations

import math

import numpy as np

from holoforce.constraints import CustomConstraint, UncertainConstraint
from holoforce.robot import Robot


def ellipse(
    robot: Robot,
    center=(0.3, 0.2),
    semi_axes=(1.5, 1.2),
    true_center=None,
    true_semi_axes=None,
    frame: str = "ee",
    reference_q=(0.3, 1.5),
    true_robot: Robot | None = None,
) -> UncertainConstraint:
    """The nominal ellipse on ``robot`` and the true one on ``true_robot`` (m = 1).

    Args:
        robot: the nominal robot (the paper's arm, "paper_two_link").
        center: (c_x, c_z) of the nominal ellipse (m).
        semi_axes: (a, b), the semi-axes along world x and z (m).
        true_center, true_semi_axes: the true ellipse (default: the nominal one).
        frame: the frame whose origin is held on the ellipse.
        reference_q: a configuration near the ellipse (first Newton start of ψ).
        true_robot: the plant's robot (default: ``robot``).
    """
    nominal = _on_ellipse(robot, center, semi_axes, frame, reference_q, "ellipse")
    true = _on_ellipse(
        robot if true_robot is None else true_robot,
        center if true_center is None else true_center,
        semi_axes if true_semi_axes is None else true_semi_axes,
        frame,
        reference_q,
        "ellipse (true)",
    )
    return UncertainConstraint(nominal, true)


def _on_ellipse(robot: Robot, center, semi_axes, frame, reference_q, name) -> CustomConstraint:
    cx, cz = (float(v) for v in center)
    a, b = (float(v) for v in semi_axes)
    if not (a > 0 and b > 0):
        raise ValueError(f"semi_axes must be positive, got {semi_axes!r}")
    c = np.array([cx, 0.0, cz])
    W = np.diag([1.0 / a**2, 0.0, 1.0 / b**2])
    s = math.sqrt(a * b)

    def surface(q):
        """(u, ρ, G) at q: the tip relative to the centre, ρ and G = ∂φ/∂p (3,)."""
        u = robot.frame_position(q, frame) - c
        rho = math.sqrt(u @ W @ u)
        return u, rho, s * (W @ u) / rho

    def hessian(u, rho):
        Wu = W @ u
        return s * (W / rho - np.outer(Wu, Wu) / rho**3)

    def phi(q, t):
        return np.array([s * (surface(q)[1] - 1.0)])

    def jacobian(q, t):
        return (surface(q)[2] @ robot.frame_jacobian(q, frame)[:3]).reshape(1, -1)

    def jacobian_dot(q, dq, t):
        u, rho, G = surface(q)
        Jp = robot.frame_jacobian(q, frame)[:3]
        Jdp = robot.frame_jacobian_dot(q, dq, frame)[:3]
        return (G @ Jdp + (Jp @ dq) @ hessian(u, rho) @ Jp).reshape(1, -1)

    def drift(q, dq, t):
        u, rho, G = surface(q)
        pdot = robot.frame_jacobian(q, frame)[:3] @ dq
        a0 = robot.frame_jacobian_dot(q, dq, frame)[:3] @ dq
        return np.array([G @ a0 + pdot @ hessian(u, rho) @ pdot])

    return CustomConstraint(
        robot,
        1,
        phi,
        jacobian=jacobian,
        drift=drift,
        jacobian_dot=jacobian_dot,
        time_invariant=True,
        frame=frame,
        partition=["joint2"],
        reference_q=list(reference_q),
        name=name,
    )
