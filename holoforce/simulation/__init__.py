"""The true plant and the simulator: friction, disturbances, noise, integrators, scenarios, logs.

``simulate(scenario) -> Log`` runs a scenario file (examples/*.toml) end to end;
:class:`TruePlant`, :class:`ClosedLoop` and :func:`run` are the pieces it is built from.
"""

from .closed_loop import ClosedLoop, SimulationOptions, run
from .disturbance import Disturbance, SignalDisturbance, sinusoidal_disturbance
from .friction import JointFriction, TangentialFriction
from .integrator import RK2, RK4, Integrator, SemiImplicitEuler, make_integrator
from .log import Log
from .noise import ForceLowPass, MeasurementNoise
from .plant import InitialStateWarning, PlantSolution, TruePlant, Unstructured
from .scenario import DEFAULT_SCENARIO, Scenario, load_scenario, scenario_from_dict
from .simulate import Simulation, build_simulation, simulate

__all__ = [
    "DEFAULT_SCENARIO",
    "RK2",
    "RK4",
    "ClosedLoop",
    "Disturbance",
    "ForceLowPass",
    "InitialStateWarning",
    "Integrator",
    "JointFriction",
    "Log",
    "MeasurementNoise",
    "PlantSolution",
    "Scenario",
    "SemiImplicitEuler",
    "SignalDisturbance",
    "Simulation",
    "SimulationOptions",
    "TangentialFriction",
    "TruePlant",
    "Unstructured",
    "build_simulation",
    "load_scenario",
    "make_integrator",
    "run",
    "scenario_from_dict",
    "simulate",
    "sinusoidal_disturbance",
]
