"""``simulate(scenario) -> Log``: build everything a scenario describes, integrate, log.

From a :class:`~holoforce.scenario.Scenario` (validated once, by its typed parts):

1. the nominal robot (``Robot.load``) and its parameterisation (what the controller knows);
2. the true robot: ``nominal.perturbed(**plant.robot_errors())`` when the scenario gives
   any, else the constraint definition's ``[uncertainty.robot]``, else the nominal robot;
3. the constraint (a named definition or an inline one, a user's own φ included): ``.nominal``
   for the controller, ``.true`` for the plant;
4. the controller, ``holoforce.control.factory.make_controller(kind, ...)``, on the nominal
   robot, parameterisation and constraint only;
5. the true plant (friction, surface friction, disturbance, unstructured terms), sensors
   (noise, force low-pass) and the initial state projected onto the true constraint;
6. the integration (:func:`holoforce.simulation.closed_loop.run`, or the compiled core's
   :func:`holoforce.simulation.compiled.run_compiled` per ``simulation.backend``).

What needs the robot (sizes, frames, joint names) is checked here; errors name the file and
the key (:class:`ScenarioError`).
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import usercode
from ..constraints import build_constraint, load_constraint
from ..constraints.constraint import Constraint
from ..constraints.plane import PlaneConstraint
from ..control.controller import Controller
from ..control.factory import make_controller
from ..exceptions import (
    HoloforceError,
    ResourceLimitError,
    RunInterrupted,
    ScenarioError,
    SimulationError,
    UserCodeError,
)
from ..reference.task_space import task_space_from_spec
from ..robot import Robot
from ..robot.parameters import BaseParameterization, StandardParameterization
from ..scenario import Scenario, load_scenario
from ..signals import Signal, signal_from_spec
from .budget import Budget
from .build_cache import BuildCache
from .closed_loop import ClosedLoop, SimulationOptions, run
from .compiled import choose_backend, run_compiled
from .disturbance import SignalDisturbance
from .friction import JointFriction, TangentialFriction
from .log import MAX_META_MB, Log
from .noise import ForceLowPass, MeasurementNoise
from .plant import TruePlant, Unstructured
from .progress import Progress, ProgressBar, progress_callback
from .records import RunRecords


@dataclass
class Simulation:
    """Everything built from a scenario, ready to :meth:`run`."""

    scenario: Scenario
    robot: Robot  #: nominal robot (the controller's)
    true_robot: Robot  #: the plant's robot
    parameterization: Any
    constraint: Any  #: the UncertainConstraint (.nominal, .true)
    q1d: Signal
    lambda_d: Signal
    controller: Controller
    plant: TruePlant
    loop: ClosedLoop
    q0: np.ndarray  #: initial q on the true constraint (or as given, unprojected)
    dq0: np.ndarray
    options: SimulationOptions
    meta: dict
    engine: Any = None  #: the MuJoCo engine (``plant.engine = "mujoco"``), else None

    def run(self, progress: Progress | bool | None = None) -> Log:
        """Integrate (raises DivergenceError with the partial log if the run diverges).

        ``progress``: ``True`` shows a progress bar (:class:`ProgressBar`), a callable
        ``progress(t, t_end)`` is called about 200 times.
        """
        callback = progress_callback(progress)
        backend = choose_backend(self)  # BackendError for an impossible "compiled"
        self.meta["backend"] = backend.to_dict()
        try:
            with isolated("during the run"):
                return self._run(backend, callback)
        finally:
            if isinstance(callback, ProgressBar):
                callback.close()

    def _run(self, backend, callback) -> Log:
        if self.engine is not None:
            return self.engine.run(
                self.loop, self.q0, self.dq0, self.options, callback, self.meta
            )
        if backend.name == "compiled":
            return run_compiled(self, callback)
        return run(self.loop, self.q0, self.dq0, self.options, progress=callback, meta=self.meta)


def simulate(
    scenario_or_path: Scenario | str | Path | None = None,
    progress: Progress | bool | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> Log:
    """Run a scenario (a :class:`Scenario`, a file, or the default paper scenario) to a Log.

    Args:
        scenario_or_path: the scenario or its TOML file.
        progress: ``True`` shows a progress bar of the simulated time; a callable
            ``progress(t, t_end)`` is called about 200 times during the run.
        overrides: dotted-key overrides (``{"simulation.duration": 1.0}``).

    Raises:
        ScenarioError: the scenario is invalid (names the file and key).
        DivergenceError: the run diverged; ``.log`` is the log up to that time.
    """
    return build_simulation(scenario_or_path, overrides=overrides).run(progress)


def build_simulation(
    scenario_or_path: Scenario | str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    *,
    cache: BuildCache | None = None,
) -> Simulation:
    """Build the robot, constraint, controller, plant and initial state of a scenario.

    User code that it runs (a python constraint's factory and φ) runs isolated
    (:mod:`holoforce.usercode`): ``sys.exit()``, a ``KeyboardInterrupt`` it raises, an
    ``os.chdir`` or any error of its own is a :class:`UserCodeError` naming its function.

    ``cache``: the :class:`~holoforce.simulation.build_cache.BuildCache` of the worker that
    builds one case after another (a sweep's): the pieces whose scenario sections are those
    of its last build are reused (:data:`ROBOT_READS`, :data:`TRUE_ROBOT_READS`,
    :data:`CHECK_READS`). ``None``: everything is made.
    """
    with isolated("while the simulation was built (before the run)"):
        return _build(scenario_or_path, overrides, BuildCache() if cache is None else cache)


@contextlib.contextmanager
def isolated(stage: str) -> Iterator[None]:
    """Run holoforce code that calls user code: an error that user code raised (and that no
    holoforce layer reported) becomes a :class:`UserCodeError` naming the function and the
    stage; holoforce's own errors and a Ctrl-C pass unchanged."""
    with usercode.guard():
        try:
            yield
        except (HoloforceError, RunInterrupted):
            raise
        except KeyboardInterrupt as exc:
            if usercode.from_signal(exc):
                raise
            raise _user_failure(exc, stage) from exc
        except usercode.USER_ERRORS as exc:
            failure = _user_failure(exc, stage)
            if failure is None:
                raise
            raise failure from exc


def _user_failure(exc: BaseException, stage: str) -> UserCodeError | None:
    """The UserCodeError of ``exc`` raised by user code ``stage``, or None when no user
    function raised it (an error of holoforce's own, or of a library: raised unchanged)."""
    where = usercode.user_function(exc)
    if not where and not isinstance(exc, SystemExit | KeyboardInterrupt):
        return None
    return UserCodeError(
        f"user code failed {stage}: {usercode.describe(exc)}"
        + (f", raised in {where}" if where else ""),
        function=where,
    )


#: What each reusable piece of a build reads (its key in a BuildCache): the nominal robot and
#: its parameterisation read [robot], the limits and the folder; the true robot also reads
#: plant's robot errors (link_lengths, mass_scale...); the pre-run check of the desired motion
#: (q2 = ψ*(q1d(t), t) on the NOMINAL constraint) reads the nominal robot's, [constraint],
#: [desired], the duration and which controller checks (never the gains or the plant).
ROBOT_READS = "robot, simulation.limits, base_dir"
TRUE_ROBOT_READS = f"{ROBOT_READS}, plant.robot_errors()"
CHECK_READS = f"{ROBOT_READS}, constraint, desired, simulation.duration, controller.kind"


def _robot_key(scn: Scenario) -> tuple:
    """The key of :data:`ROBOT_READS` (the others add theirs to it)."""
    return (scn.robot, scn.simulation.limits, scn.base_dir)


def _build(scenario_or_path, overrides, cache: BuildCache) -> Simulation:
    if isinstance(scenario_or_path, Scenario):
        scn = scenario_or_path.with_overrides(overrides)
    else:
        scn = load_scenario(scenario_or_path, overrides=overrides)
    robot_key = _robot_key(scn)
    robot, parameterization = cache.get("robot", robot_key, lambda: _robot_and_parameters(scn))
    true_robot_given = cache.get(
        "true_robot", (robot_key, scn.plant.robot_errors()), lambda: _true_robot(scn, robot)
    )  # TRUE_ROBOT_READS
    uc = _constraint(scn, robot, true_robot_given)
    nominal, true = uc.nominal, uc.true
    n, m = robot.nv, nominal.m
    budget(scn, n, m, parameterization)
    q1d = _desired_q1(scn, nominal, n - m)
    lambda_d = _signal(scn, scn.desired.lambda_, "desired.lambda", m)
    controller = _controller(scn, robot, parameterization, nominal, q1d, lambda_d)
    reads = (robot_key, scn.constraint, scn.desired, scn.simulation.duration, scn.controller.kind)
    cache.get("desired_check", reads, lambda: _check_desired(scn, controller) or True)
    plant = _plant(scn, true)
    noise, sensor = _sensors(scn, n, m)
    loop = _guard(scn, "plant", lambda: ClosedLoop(plant, controller, q1d, lambda_d, noise, sensor))
    options = _options(scn)
    q0, dq0, initial_meta = _initial_state(scn, plant)
    meta = _meta(scn, robot, true.robot, parameterization, uc, controller, plant, initial_meta)
    _check_meta_size(scn, meta)
    meta["true_robot_source"] = (
        "scenario [plant]" if true_robot_given is not None
        else "constraint [uncertainty.robot]" if true.robot is not robot
        else "nominal robot"
    )  # fmt: skip
    engine = _engine(scn, plant, lambda_d)
    if engine is not None:
        meta["choices"]["plant_engine"] = engine.describe()
    return Simulation(
        scn, robot, true.robot, parameterization, uc, q1d, lambda_d, controller, plant, loop,
        q0, dq0, options, meta, engine,
    )  # fmt: skip


# --- the pieces ------------------------------------------------------------------------------


def nominal_problem(scn: Scenario) -> tuple[Robot, Constraint]:
    """The nominal robot and constraint of a scenario, and nothing else (no plant, no run):
    their sizes n and m are what the gains must fit."""
    robot = _nominal_robot(scn)
    return robot, _constraint(scn, robot, None).nominal


def budget(scn: Scenario, n: int, m: int, parameterization=None) -> Budget:
    """The run's estimated steps, log size and wall time; refused beyond ``[simulation.limits]``.

    Raises:
        ResourceLimitError: the run exceeds a limit (the message has the numbers and the fix).
    """
    sim = scn.simulation
    parameters = len(getattr(parameterization, "names", ()) or ())
    substeps = scn.plant.mujoco.substeps if scn.plant.engine == "mujoco" else 0
    cost = Budget.of(
        sim.duration, sim.step, sim.log_every, n=n, m=m, parameters=parameters, substeps=substeps
    )
    cost.check(sim.limits, source=scn.source, duration=sim.duration, step=sim.step)
    return cost


def _check_meta_size(scn: Scenario, meta: dict) -> None:
    """Refuse, before the run, metadata larger than a log may hold when it is read back
    (:data:`~holoforce.simulation.log.MAX_META_MB`): a 100 MB ``scenario.description`` would
    make an 800 MB log that no reader accepts."""
    size = len(json.dumps(meta))
    if size > MAX_META_MB * 1e6:
        raise ResourceLimitError(
            f"{scn.source}: the run's metadata would be {size / 1e6:.4g} MB (the scenario's "
            f"text and table, its scenario.description...), more than the {MAX_META_MB:g} MB a "
            "log may hold; shorten the scenario's text (scenario.description)"
        )


def _guard(scn: Scenario, key: str, build):
    """Run a constructor; a holoforce error becomes a ScenarioError naming the file and key."""
    try:
        return build()
    except ScenarioError:
        raise
    except HoloforceError as exc:
        raise scn.error(key, str(exc)) from exc


def _nominal_robot(scn: Scenario) -> Robot:
    spec, limits = scn.robot, scn.simulation.limits
    base = Path(scn.base_dir) if scn.base_dir else Path.cwd()
    dirs = [base / d for d in spec.package_dirs] if spec.package_dirs else None
    return _guard(
        scn,
        "robot.model",
        lambda: Robot.load(
            spec.model, lock=spec.lock, package_dirs=dirs, base=spec.base,
            max_links=limits.max_links, max_joints=limits.max_joints,
        ),
    )


def _robot_and_parameters(scn: Scenario):
    robot = _nominal_robot(scn)
    return robot, _parameterization(scn, robot)


def _parameterization(scn: Scenario, robot: Robot):
    spec = scn.robot.parameterization
    if spec.kind == "paper_two_link":
        from ..models.paper_two_link import PaperTwoLinkParameterization

        if robot.nv != 2:
            raise scn.error(
                "robot.parameterization.kind",
                f"'paper_two_link' is the paper's 2-joint arm; robot {robot.name!r} has "
                f"{robot.nv} joints (use 'standard' or 'base')",
            )
        return _guard(
            scn,
            "robot.parameterization",
            lambda: PaperTwoLinkParameterization(
                kappa=spec.kappa, theta=spec.theta, coulomb_band=spec.coulomb_band
            ),
        )
    standard = _guard(
        scn,
        "robot.parameterization",
        lambda: StandardParameterization(
            robot, friction=spec.friction, coulomb_band=spec.coulomb_band
        ),
    )
    if spec.kind == "standard":
        return standard
    return _guard(scn, "robot.parameterization", lambda: BaseParameterization(standard))


def _true_robot(scn: Scenario, robot: Robot) -> Robot | None:
    changes = scn.plant.robot_errors()
    if not changes:
        return None
    return _guard(scn, "plant", lambda: robot.perturbed(name=f"{robot.name}_true", **changes))


def _constraint(scn: Scenario, robot: Robot, true_robot: Robot | None):
    spec = scn.constraint
    if spec.definition is not None:
        return _guard(
            scn,
            "constraint",
            lambda: build_constraint(
                spec.definition, robot, true_robot, source=f"{scn.source} [constraint]",
                base_dir=spec.base_dir,
            ),
        )  # fmt: skip
    return _guard(
        scn,
        "constraint.name",
        lambda: load_constraint(
            spec.name, robot, true_robot=true_robot, overrides=spec.dotted_overrides(),
            base_dir=spec.base_dir,
        ),
    )  # fmt: skip


def _signal(scn: Scenario, spec, key: str, size: int) -> Signal:
    return _guard(scn, key, lambda: signal_from_spec(spec, size=size, what=key))


def _desired_q1(scn: Scenario, nominal, size: int) -> Signal:
    """q1d: a signal, or the q1 of a task-space path on the NOMINAL constraint."""
    spec = scn.desired
    if not spec.task_space:
        return _signal(scn, spec.q1, "desired.q1", size)
    duration = scn.simulation.duration
    return _guard(scn, "desired.q1", lambda: task_space_from_spec(spec.q1, nominal, duration))


def _controller(scn: Scenario, robot, parameterization, nominal, q1d, lambda_d) -> Controller:
    spec = scn.controller
    return _guard(
        scn,
        "controller",
        lambda: make_controller(
            spec.kind,
            robot=robot,
            parameterization=parameterization,
            constraint=nominal,
            q1d=q1d,
            lambda_d=lambda_d,
            gains=spec.gains,
            options=spec.law_options(),
        ),
    )


#: The desired motion is checked before the run at times this far apart (s), at most
#: MAX_TRAJECTORY_CHECKS + 1 of them (then evenly spread: 50 ms apart over a 10 s run; the
#: check costs about 0.1 s on the paper's arm).
TRAJECTORY_CHECK_SPACING = 0.01
MAX_TRAJECTORY_CHECKS = 200


def _check_desired(scn: Scenario, controller) -> None:
    """Refuse a desired motion that leaves the nominal constraint's feasible region.

    The law's ``check_trajectory``: q2 = ψ*(q1d(t), t) exists and A2 is well conditioned at
    evenly spaced times of the run (see TRAJECTORY_CHECK_SPACING). Without it such a run ends
    in large force errors or a divergence far from the cause.
    """
    check = getattr(controller, "check_trajectory", None)
    if check is None:
        return
    duration = scn.simulation.duration
    count = min(MAX_TRAJECTORY_CHECKS, math.ceil(duration / TRAJECTORY_CHECK_SPACING)) + 1
    with isolated("in the pre-run check of desired.q1 (q2 = ψ*(q1d(t), t) at the run's times)"):
        _guard(scn, "desired.q1", lambda: check(np.linspace(0.0, duration, count)))


def _plant(scn: Scenario, true) -> TruePlant:
    robot, n = true.robot, true.robot.nv
    spec = scn.plant
    friction = _guard(
        scn, "plant.friction", lambda: JointFriction.from_record(spec.friction, n)
    )
    tangential = _tangential_friction(scn, true) if spec.tangential_friction.active else None
    disturbance = None
    if spec.disturbance is not None:
        disturbance = _guard(
            scn, "plant.disturbance", lambda: SignalDisturbance(spec.disturbance, n)
        )
    unstructured = _guard(
        scn, "plant.unstructured", lambda: Unstructured.from_record(spec.unstructured)
    )
    sim = scn.simulation
    return _guard(
        scn,
        "plant",
        lambda: TruePlant(
            robot,
            true,
            friction=friction,
            tangential_friction=tangential,
            disturbance=disturbance,
            unstructured=unstructured,
            baumgarte_alpha=sim.baumgarte_alpha,
            baumgarte_beta=sim.baumgarte_beta,
            solver=sim.solver,
        ),
    )


def _engine(scn: Scenario, plant: TruePlant, lambda_d: Signal):
    """The MuJoCo engine when ``plant.engine = "mujoco"`` (None for the ideal plant)."""
    if scn.plant.engine == "ideal":
        return None
    from .mujoco import mujoco_engine

    return _guard(scn, "plant.engine", lambda: mujoco_engine(scn, plant, lambda_d))


def _tangential_friction(scn: Scenario, true) -> TangentialFriction:
    """Surface friction at the contact frame (the constraint's unless the scenario names one)."""
    tf = scn.plant.tangential_friction.to_table()
    frame = tf.pop("frame", None) or getattr(true, "frame", None)
    if frame is None:
        raise scn.error(
            "plant.tangential_friction.frame",
            f"the constraint {true.name!r} has no contact frame: give one",
        )
    if "local_point" not in tf and getattr(true, "frame", None) == frame:
        lp = getattr(true, "local_point", None)
        tf["local_point"] = None if lp is None else np.asarray(lp, dtype=float)
    if isinstance(true, PlaneConstraint):
        tf["normal"] = true.normal  # constant: no least-squares normal per call
    return _guard(scn, "plant.tangential_friction", lambda: TangentialFriction(frame, **tf))


def _sensors(scn: Scenario, n: int, m: int):
    spec = scn.plant.noise
    seed = scn.simulation.seed
    noise = _guard(
        scn,
        "plant.noise",
        lambda: MeasurementNoise(n, m, q=spec.q, dq=spec.dq, lam=spec.lam, seed=seed),
    )
    hz = spec.force_lowpass_hz
    sensor = _guard(scn, "plant.noise.force_lowpass_hz", lambda: ForceLowPass(hz)) if hz else None
    return noise, sensor


def _options(scn: Scenario) -> SimulationOptions:
    return _guard(scn, "simulation", lambda: SimulationOptions.from_record(scn.simulation))


def _initial_state(scn: Scenario, plant: TruePlant):
    spec = scn.plant.initial
    n = plant.n
    q = np.asarray(spec.q, dtype=float)
    dq = np.asarray(spec.dq if spec.dq is not None else [0.0] * n, dtype=float)
    for key, arr in (("plant.initial.q", q), ("plant.initial.dq", dq)):
        if arr.shape != (n,):
            raise scn.error(key, f"expected {n} numbers (one per joint), got {arr.tolist()}")
    try:
        q0, dq0 = plant.initial_state(
            q, dq, 0.0, project=spec.project, max_offset=spec.max_offset
        )
    except SimulationError as exc:
        raise scn.error("plant.initial.q", str(exc)) from exc
    info = {
        "q_given": q.tolist(),
        "dq_given": dq.tolist(),
        "q0": q0.tolist(),
        "dq0": dq0.tolist(),
        "projected": bool(spec.project),
        "phi0": plant.residual(q0, 0.0).tolist(),
    }
    return q0, dq0, info


def _meta(scn, robot, true_robot, parameterization, uc, controller, plant, initial) -> dict:
    """The log's metadata (the layout rfc/0003-simulation.md documents).

    ``scenario`` is the validated scenario (:meth:`Scenario.to_table`), unchanged:
    :meth:`Scenario.from_log` rebuilds the run from it.
    """
    from .. import __version__

    describe = getattr(controller, "describe", None)
    true = uc.true
    tf = plant.tangential_friction
    spec = scn.robot
    njoints = robot.model.njoints
    kappa = spec.parameterization.kappa if spec.parameterization.kind == "paper_two_link" else None
    control_rate = scn.simulation.control_rate
    meta = _jsonable(
        {
            "version": __version__,
            "scenario_name": scn.name,
            "scenario_path": scn.source if scn.path is not None else None,
            "scenario_base_dir": scn.base_dir,
            "scenario_text": scn.text,
            "scenario": None,  # below: plain already (JSON's types), not walked again
            "overrides": scn.overrides,
            "joint_names": robot.joint_names,
            "joint_types": [robot.model.joints[j].shortname() for j in range(1, njoints)],
            "robot": {
                "model": spec.model,
                "lock": spec.lock,
                "name": robot.name,
                "urdf": robot.urdf_path,
                "true_name": true_robot.name,
                "true_urdf": true_robot.urdf_path,
                "joint_names": robot.joint_names,
                "parameterization": spec.parameterization.kind,
                "parameter_names": list(getattr(parameterization, "names", ())),
            },
            "plant_robot": scn.plant.robot_errors(),
            "constraint": {
                "name": scn.constraint.label,
                "overrides": scn.constraint.overrides,
                "nominal": uc.nominal.name,
                "true": true.name,
                "frame": getattr(true, "frame", None),
            },
            "frame": getattr(true, "frame", None),
            "controller": {
                "kind": scn.controller.kind,
                "class": type(controller).__name__,
                "state_labels": controller.state_labels(),
                **({"describe": describe()} if callable(describe) else {}),
            },
            "records": RunRecords(
                name=scn.name,
                law=getattr(controller, "record", None),
                run=scn.simulation,
                friction=JointFriction.from_record(scn.plant.friction, plant.n).record,
                parameter_names=tuple(getattr(parameterization, "names", ())),
            ).to_table(),
            "initial": initial,
            "transient": scn.simulation.transient,
            "choices": {
                "kappa": kappa,
                "tangential_friction_direction": None if tf is None else tf.direction,
                "project_initial_state": bool(scn.plant.initial.project),
                "control": "continuous" if not control_rate
                else f"zero-order hold at {control_rate} Hz",
                "controller_options": scn.controller.law_options().to_dict(),
                "plant_solver": plant.solver,
                "baumgarte": [plant.alpha, plant.beta],
                "project_every_step": bool(scn.simulation.project_every_step),
            },
        }
    )
    meta["scenario"] = scn.to_table()
    return meta


def _jsonable(x):
    """Plain JSON types (NumPy arrays and scalars to lists and floats, paths to strings)."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    if x is None or isinstance(x, str | int | float | bool):
        return x
    return repr(x)
