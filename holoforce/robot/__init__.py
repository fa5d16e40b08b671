"""Robot models on Pinocchio: dynamics, frame kinematics, regressors, perturbed copies."""

from .configuration import Configuration
from .examples import example_names, find_example
from .robot import PROJECT_URDF_DIR, Robot, project_robot_names

__all__ = [
    "PROJECT_URDF_DIR",
    "Configuration",
    "Robot",
    "example_names",
    "find_example",
    "project_robot_names",
]
