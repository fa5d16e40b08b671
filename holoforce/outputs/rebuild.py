"""Rebuilding a logged run: its robot and constraints, from the scenario stored in its log.

:meth:`holoforce.scenario.Scenario.from_log` reads the validated scenario a run stored in its
metadata; :func:`simulation_of` builds that scenario again (not run), which gives the nominal
and true robots, the constraint pair, the controller and the plant exactly as the run had them.
The 3-D view (:func:`scene_from_log`), the L2 criterion and the report all rebuild through it.
A run assembled by hand (no scenario) is drawn from the robot and constraints passed in.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np

from ..exceptions import HoloforceError, LogError
from ..robot import Robot
from ..scenario import Scenario


def simulation_of(log, overrides=None):
    """The :class:`~holoforce.simulation.Simulation` of a logged run, rebuilt (not run).

    Args:
        log: the log (its ``meta["scenario"]``).
        overrides: dotted-key overrides on top (e.g. another ``controller.kind``).

    Raises:
        LogError: the log has no scenario, or it no longer builds.
    """
    from ..simulation.simulate import build_simulation

    scenario = Scenario.from_log(log)
    plant_log = logging.getLogger("holoforce.simulation.plant")
    level = plant_log.level
    plant_log.setLevel(logging.WARNING)  # the run already said how q(0) was projected
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return build_simulation(scenario, overrides=overrides)
    except HoloforceError as exc:
        raise LogError(f"cannot rebuild the run of the log from its scenario: {exc}") from exc
    finally:
        plant_log.setLevel(level)


@dataclass
class RebuiltRun:
    """The robot and constraints of a logged run."""

    draw_robot: Robot  #: the plant's robot (the true one if the constraint is uncertain)
    true_constraint: object | None = None
    nominal_constraint: object | None = None
    title: str = ""


def rebuild_run(log, robot: Robot | None = None, constraint=None) -> RebuiltRun:
    """The robot and constraints of a log.

    Args:
        log: the log.
        robot: the robot of a run assembled by hand (its log has no scenario); for a
            scenario's run, checked to be the run's robot.
        constraint: with ``robot``, the run's constraint (an UncertainConstraint, or one
            Constraint drawn as the true surface).

    Raises:
        LogError: the log has no scenario and no robot is given, or the log's q does not fit
            the robot.
    """
    from .plots import log_meta, run_title  # here: matplotlib only to draw (never in a sweep)

    title = run_title(log_meta(log))
    meta = log_meta(log)
    if isinstance(meta.get("scenario"), dict):
        sim = simulation_of(log)
        if robot is not None and robot.nq != sim.robot.nq:
            raise LogError(
                f"the log comes from robot {sim.robot.name!r}, not from the given robot "
                f"{robot.name!r}"
            )
        _check_width(log, sim.true_robot)
        return RebuiltRun(sim.true_robot, sim.constraint.true, sim.constraint.nominal, title)
    if robot is None:
        raise LogError(
            "the log's metadata holds no scenario (a run assembled by hand): pass the robot "
            "of the run (and its constraint) to draw it"
        )
    _check_width(log, robot)
    nominal = getattr(constraint, "nominal", None)
    true = getattr(constraint, "true", constraint)
    return RebuiltRun(getattr(true, "robot", robot), true, nominal, title)


def scene_from_log(log, robot=None, show_robot: bool = True, constraint=None):
    """The :class:`~holoforce.outputs.scene.RunScene` of a logged run (see :func:`rebuild_run`).

    Raises:
        LogError: the log is not a log, or does not fit the robot.
    """
    from .scene import RunScene  # meshcat: only for the 3-D view, not for a sweep's metrics

    for name in ("t", "q", "lam", "lam_d"):
        if getattr(log, name, None) is None:
            raise LogError(f"not a log: it has no array {name!r}")
    run = rebuild_run(log, robot, constraint)
    return RunScene(
        robot=run.draw_robot,
        t=log.t,
        q=log.q,
        lam=log.lam,
        lam_d=log.lam_d,
        true_constraint=run.true_constraint,
        nominal_constraint=run.nominal_constraint,
        show_robot=show_robot,
        title=run.title,
        contact=getattr(log, "extra", {}).get("contact"),
    )


def _check_width(log, robot: Robot) -> None:
    width = np.shape(log.q)[1] if np.ndim(log.q) == 2 else None
    if width != robot.nq:
        raise LogError(
            f"log q has width {width} but robot {robot.name!r} has nq = {robot.nq}: the log "
            "comes from another robot"
        )
