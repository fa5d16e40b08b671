"""What a run will cost before it starts: steps, log memory and wall time, against the limits.

A run of duration T with step h takes N = T / h integration steps and logs one row in
``log_every`` (plus the last), each row about ``8 (1 + 4n + 4m + 4(n − m) + r)`` bytes (q, q̇,
τ, λ, λd, λ_meas, φ, q1d, q̇1d, e_m, s and θ̂, r the parameters). The wall time is
estimated at :data:`SECONDS_PER_STEP` a step, a typical cost of one RK4 step of a small arm on
one core (a rough figure: larger robots take longer), and each MuJoCo step of the contact engine
(``plant.mujoco.substeps`` of them per step) at :data:`SECONDS_PER_SUBSTEP`. The memory of the
run is the log and the working memory of the law and the plant: ``8 (r² + n r + n²)`` bytes a
few times over (the adaptation gain Γ is r × r, the regressor n × r) and
:data:`BYTES_PER_JOINT_CUBED` n³, measured (the peak resident memory of 3-step runs of chains
of 20, 40 and 80 joints grows as n³: +280 MB at n = 80; a 300-joint chain took 12.4 GB).
:meth:`Budget.check` refuses a run beyond the scenario's ``[simulation.limits]`` (or the memory
this machine has free) with the numbers and what to change.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

from ..exceptions import ResourceLimitError

#: Estimated wall-clock seconds of one integration step (one core, a small arm, RK4).
SECONDS_PER_STEP = 1e-3

#: Estimated wall-clock seconds of one MuJoCo step (``plant.engine = "mujoco"``: a small model).
SECONDS_PER_SUBSTEP = 2e-5

#: Copies of the law's r × r and n × r matrices counted in the working memory.
_WORKING_COPIES = 4

#: The working memory that grows as n³ (bytes per joint³; measured on chains, see above).
BYTES_PER_JOINT_CUBED = 550

#: Bytes of one float in the log.
_FLOAT = 8


def available_memory() -> int | None:
    """Bytes of memory this machine has available (``MemAvailable``; ``None`` if unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def steps_of(duration: float, step: float) -> int:
    """The number of integration steps of a run, ``round(duration / step)`` (≥ 0)."""
    ratio = duration / step
    return round(ratio) if math.isfinite(ratio) and ratio < sys.maxsize else sys.maxsize


@dataclass(frozen=True)
class Budget:
    """The estimated cost of one run.

    Attributes:
        steps: integration steps N = duration / step.
        rows: logged rows, N / log_every + 1.
        row_bytes: bytes of one logged row (an estimate).
        seconds: estimated wall time (s).
        log_every: the logging decimation it was computed with.
    """

    steps: int
    rows: int
    row_bytes: int
    seconds: float
    log_every: int
    substeps: int = 0  #: MuJoCo steps per step (0: the ideal plant)
    working_bytes: int = 0  #: the law's matrices (Γ, the regressor, M)

    @classmethod
    def of(
        cls,
        duration: float,
        step: float,
        log_every: int,
        *,
        n: int,
        m: int,
        parameters: int = 0,
        substeps: int = 0,
    ) -> Budget:
        """The budget of a run of ``duration`` s at ``step`` s for n joints and m constraints
        (``parameters`` r of the law, ``substeps`` MuJoCo steps per step)."""
        steps = steps_of(duration, step)
        floats = 1 + 4 * n + 4 * m + 4 * (n - m) + parameters
        r = parameters
        per_step = SECONDS_PER_STEP + substeps * SECONDS_PER_SUBSTEP
        return cls(
            steps=steps,
            rows=steps // log_every + 1,
            row_bytes=_FLOAT * floats,
            seconds=float(steps) * per_step,
            log_every=int(log_every),
            substeps=int(substeps),
            working_bytes=_WORKING_COPIES * _FLOAT * (r * r + n * r + n * n)
            + BYTES_PER_JOINT_CUBED * n**3,
        )

    @property
    def log_bytes(self) -> int:
        """Bytes of the log held in memory during the run."""
        return self.rows * self.row_bytes

    def problems(self, limits, available: int | None = None) -> list[str]:
        """What exceeds ``limits`` (a :class:`~holoforce.scenario.simulation.LimitsSpec`)."""
        found = []
        if self.steps > limits.max_steps:
            found.append(
                f"{self.steps:.3g} integration steps (simulation.limits.max_steps = "
                f"{limits.max_steps:.3g})"
            )
        log_mb = self.log_bytes / 1e6
        if log_mb > limits.max_log_mb:
            found.append(
                f"a log of {format_bytes(self.log_bytes)} in memory "
                f"(simulation.limits.max_log_mb = {limits.max_log_mb:g})"
            )
        elif available is not None and self.log_bytes + self.working_bytes > available:
            found.append(
                f"a log of {format_bytes(self.log_bytes)} and "
                f"{format_bytes(self.working_bytes)} of the law's matrices, more than the "
                f"{format_bytes(available)} of memory available"
            )
        hours = self.seconds / 3600
        if hours > limits.max_hours:
            mujoco = (
                f" and {self.substeps:.3g} MuJoCo steps a step at ~{SECONDS_PER_SUBSTEP:g} s "
                "each (plant.mujoco.substeps)" if self.substeps else ""
            )
            found.append(
                f"about {format_duration(self.seconds)} of wall time at ~{SECONDS_PER_STEP:g} s "
                f"a step{mujoco} (simulation.limits.max_hours = {limits.max_hours:g})"
            )
        return found

    def check(self, limits, *, source: str = "the scenario", duration: float, step: float) -> None:
        """Raise :class:`ResourceLimitError` if the run exceeds ``limits``, with the numbers."""
        found = self.problems(limits, available_memory())
        if not found:
            return
        advice = ["shorten simulation.duration or enlarge simulation.step"]
        if self.log_bytes / 1e6 > limits.max_log_mb / 10:
            k = max(2, math.ceil(self.log_bytes / 1e6 / max(limits.max_log_mb / 10, 1e-9)))
            k *= self.log_every
            advice.append(f"log less often (simulation.log_every = {k} keeps one row in {k})")
        advice.append(
            "or raise the limits, e.g. --set simulation.limits.max_hours=48 (see the README, "
            "'Limits')"
        )
        raise ResourceLimitError(
            f"{source}: a run of simulation.duration = {duration:g} s at simulation.step = "
            f"{step:g} s needs " + "; ".join(found) + ". To run it: " + ", ".join(advice)
        )


def format_bytes(size: float) -> str:
    """``1.5 GB``, ``300 MB``, ``12 kB`` (decimal units)."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if size >= scale:
            return f"{size / scale:.3g} {unit}"
    return f"{size:.0f} B"


def format_duration(seconds: float) -> str:
    """``3.2 h``, ``12 min``, ``40 s``."""
    if seconds >= 3600:
        return f"{seconds / 3600:.3g} h"
    if seconds >= 60:
        return f"{seconds / 60:.3g} min"
    return f"{seconds:.3g} s"
