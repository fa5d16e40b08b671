"""Exceptions raised by holoforce.

Every error that bad input can cause is one of these types, with a message that names
the problem (and, for names, lists the valid ones). Catch :class:`HoloforceError` to catch
them all.
"""

from __future__ import annotations

from collections.abc import Iterable


class HoloforceError(Exception):
    """Base class of every holoforce exception."""


def format_choices(choices: Iterable[str], limit: int = 40) -> str:
    """Render valid names for an error message: ``'a', 'b', 'c'`` (truncated past ``limit``)."""
    names = sorted(str(c) for c in choices)
    shown = ", ".join(repr(n) for n in names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown


# --- robot model ---------------------------------------------------------------------------


class RobotModelError(HoloforceError):
    """A robot model could not be loaded or used."""


class URDFNotFoundError(RobotModelError, FileNotFoundError):
    """The URDF file does not exist."""


class MalformedURDFError(RobotModelError):
    """The URDF file exists but cannot be parsed into a model."""


class UnknownRobotError(RobotModelError, KeyError):
    """No robot of that name in the project's ``urdf/`` or in example-robot-data."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0]) if self.args else ""


class UnknownFrameError(RobotModelError, KeyError):
    """The robot has no frame of that name."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class UnknownJointError(RobotModelError, KeyError):
    """The robot has no joint of that name."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class UnsupportedJointError(RobotModelError):
    """A joint the framework cannot control: more than one coordinate, or nq ≠ nv."""


class FloatingBaseError(RobotModelError):
    """A robot meant to have a floating base was asked for without fixing its base on purpose."""


class DimensionError(HoloforceError, ValueError):
    """An array has the wrong shape for the model it is used with."""


class NonFiniteError(HoloforceError, ValueError):
    """An input array contains NaN or infinity."""


class ParameterizationError(HoloforceError):
    """A regressor parameterisation is inconsistent (sizes, base parameters)."""


# --- constraints ---------------------------------------------------------------------------


class ConstraintError(HoloforceError):
    """A constraint is ill-defined or cannot be evaluated."""


class ConstraintDefinitionError(ConstraintError):
    """A constraint definition (arguments or a ``constraints/`` TOML file) is invalid."""


class UnknownConstraintError(ConstraintError, KeyError):
    """No constraint definition of that name in ``constraints/``."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class SingularPartitionError(ConstraintError):
    """A2 = ∂φ/∂q2 is singular or ill-conditioned at the chosen partition."""


class ProjectionError(ConstraintError):
    """No q2 = ψ(q1, t) was found: the surface is out of reach, or Newton did not converge."""


# --- control -------------------------------------------------------------------------------


class ControlError(HoloforceError):
    """The controller cannot be built or evaluated."""


class GainError(ControlError, ValueError):
    """Gains of the wrong size, not symmetric or not positive definite."""


class InfeasibleDesignError(ControlError):
    """The LMI (22) of the gain design has no solution for the given inputs."""


class NumericalDesignError(ControlError):
    """The LMI solver failed numerically (an inaccurate or unknown status): not infeasibility."""


class TrajectoryError(ControlError, ValueError):
    """A desired trajectory is ill-defined or leaves the constraint's feasible region."""


# --- simulation and files ------------------------------------------------------------------


class SimulationError(HoloforceError):
    """A simulation could not be run."""


class DivergenceError(SimulationError):
    """The closed loop diverged (NaN, constraint residual or torque beyond its bound).

    The log up to the failure is kept in :attr:`log` (``None`` if nothing was logged).
    """

    def __init__(self, message: str, log=None, time: float | None = None) -> None:
        super().__init__(message)
        self.log = log
        self.time = time


class UserCodeError(DivergenceError):
    """Code outside holoforce (a Python φ, a controller, a signal) raised during a run.

    A :class:`DivergenceError`, so the log up to then is kept in :attr:`log`;
    :attr:`function` names the user's function (``name() at file:line``).
    """

    def __init__(self, message: str, log=None, time: float | None = None, function: str = ""):
        super().__init__(message, log=log, time=time)
        self.function = function


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) during a run: still a KeyboardInterrupt, with the log so far in
    :attr:`log` (``None`` if nothing was logged) and the time in :attr:`time`."""

    def __init__(self, message: str, log=None, time: float | None = None) -> None:
        super().__init__(message)
        self.log = log
        self.time = time


class BackendError(SimulationError):
    """``simulation.backend = "compiled"`` and the compiled core cannot run the scenario (not
    built, built against another Pinocchio, or a feature it does not compile; the message
    names which)."""


class ResourceLimitError(SimulationError):
    """A run or a sweep is larger than its limits (steps, log memory, wall time, cases); the
    message gives the numbers, the limit and how to raise it."""


class OutputPathError(HoloforceError, OSError):
    """An output path cannot be written (a read-only or special file system, a path below a
    regular file, no permission); checked before the work starts."""


class CacheError(HoloforceError):
    """The per-user cache folder cannot be used (a symbolic link, another user's, not
    writable): the message names it and ``HOLOFORCE_CACHE_DIR``, which moves the cache."""


class OutputWriteError(HoloforceError):
    """The run finished and its log is written, but an output after it (a plot, the 3-D view,
    the report) could not be: the message says where the log is and what failed."""


class ScenarioError(HoloforceError):
    """A scenario file is malformed: the message names the file and the key."""


class LogError(HoloforceError):
    """A log file is missing, truncated or does not match what it is used with."""


class UntrustedCodeError(LogError):
    """Rebuilding a run from a log read from a file would import and run the Python code its
    scenario names (a ``kind = "python"`` constraint's factory): a log is data, so this is
    refused unless asked (``--trust-code``, ``Log.load(path, trust_code=True)``); the message
    names the file it would run."""
class OutputOptionError(HoloforceError, ValueError):
    """An unknown output of a run was asked for (``--outputs``); the message lists the valid."""


class OutputExistsError(HoloforceError, FileExistsError):
    """An output directory exists and overwriting was not requested."""


class ViewerError(HoloforceError):
    """The meshcat server could not be started or stopped answering."""


class PerturbationError(RobotModelError, ValueError):
    """A perturbation of a robot (scale, length, payload) is invalid."""
