"""``[simulation]``: how the closed loop is integrated, logged and guarded."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from ..robot.validation import MAX_JOINTS, MAX_LINKS
from .fields import Part, boolean, choice, integer, key, number, part


class Integrator(StrEnum):
    """Integration schemes (``simulation.integrator``; holoforce.simulation.integrator)."""

    RK4 = "rk4"
    RK2 = "rk2"
    SEMI_IMPLICIT_EULER = "semi_implicit_euler"


class Solver(StrEnum):
    """How the true plant solves for q̈ and λ (``simulation.solver``)."""

    KKT = "kkt"
    PINOCCHIO = "pinocchio"


INTEGRATORS = tuple(Integrator)
SOLVERS = tuple(Solver)

#: Which implementation runs the closed loop (``simulation.backend``; rfc/0008).
BACKENDS = ("auto", "compiled", "python")


@dataclass(frozen=True, kw_only=True)
class LimitsSpec(Part):
    """``[simulation.limits]``: the largest run that is started (checked before it starts).

    A run beyond one of them is refused with its numbers (steps N = duration / step, the log's
    size, the estimated wall time) and what to change; raise a limit to run it anyway.
    """

    max_steps: int = key(integer(1), 100_000_000, "most integration steps of one run")
    max_log_mb: float = key(number(positive=True), 2000.0, "largest log kept in memory (MB)")
    max_hours: float = key(number(positive=True), 12.0, "longest estimated wall time (h)")
    max_links: int = key(integer(1), MAX_LINKS, "most links of the robot's URDF")
    max_joints: int = key(integer(1), MAX_JOINTS, "most movable joints of the robot's URDF")


@dataclass(frozen=True, kw_only=True)
class SimulationSpec(Part):
    """``[simulation]``: duration, step, control rate, integrator, logging and guards: the run's
    record, the one home of these keys' defaults and checks (the run's
    :class:`~holoforce.simulation.closed_loop.SimulationOptions` and the plant's Baumgarte
    gains and solver are built from it)."""

    duration: float = key(number(positive=True), 10.0, "simulated time (s)")
    step: float = key(number(positive=True), 5e-4, "integration step (s)")
    control_rate: float = key(
        number(nonneg=True), 0.0, "controller rate (Hz; 0: continuous control)"
    )
    integrator: Integrator = key(choice(Integrator), Integrator.RK4, "the integration scheme")
    seed: int = key(integer(0), 0, "seed of the measurement noise")
    log_every: int = key(integer(1), 1, "log every k-th step")
    max_residual: float = key(number(positive=True), 0.1, "largest |φ| before divergence")
    max_torque: float = key(number(positive=True), 1e4, "largest |τ| before divergence (N·m)")
    transient: float = key(number(nonneg=True), 1.0, "start of the 'after transient' metrics (s)")
    project_every_step: bool = key(boolean(), True, "project q, q̇ onto φ = 0 after each step")
    baumgarte_alpha: float = key(number(nonneg=True), 20.0, "Baumgarte α (1/s)")
    baumgarte_beta: float = key(number(nonneg=True), 20.0, "Baumgarte β (1/s²)")
    solver: Solver = key(choice(Solver), Solver.KKT, "the plant's solver")
    backend: str = key(
        choice(BACKENDS),
        "auto",
        "the closed loop's implementation: 'compiled' (C++, holoforce._core), 'python' (the "
        "reference) or 'auto' (compiled where the scenario allows it, else Python with the reason)",
    )
    limits: LimitsSpec = part(LimitsSpec)
