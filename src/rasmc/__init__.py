"""rasmc: robust adaptive sliding-mode control of URDF manipulators, built on Pinocchio."""

from rasmc.exceptions import RasmcError
from rasmc.robot import Robot, example_robot_names
from rasmc.robots import load_robot, project_robot_names, robot_path

__version__ = "0.1.0"

__all__ = [
    "RasmcError",
    "Robot",
    "__version__",
    "example_robot_names",
    "load_robot",
    "project_robot_names",
    "robot_path",
]
