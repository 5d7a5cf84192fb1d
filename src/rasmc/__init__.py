"""rasmc: robust adaptive sliding-mode control of URDF manipulators, built on Pinocchio.

The main names are re-exported here; each lives in its own module:
:mod:`rasmc.robot`, :mod:`rasmc.regressor`, :mod:`rasmc.parameters`,
:mod:`rasmc.controllers`, :mod:`rasmc.simulation`, :mod:`rasmc.results`,
:mod:`rasmc.trajectories`, :mod:`rasmc.payload`, :mod:`rasmc.disturbances`,
:mod:`rasmc.paper`; :mod:`rasmc.viz` (3D views) and :mod:`rasmc.plots` are imported on their
own (``from rasmc import viz``).
"""

from rasmc.controllers import ComputedTorque, Controller, RobustAdaptiveSMC
from rasmc.exceptions import RasmcError
from rasmc.parameters import (
    Parameterization,
    Partition,
    base_parameters,
    full_parameters,
    linear_parameters,
    paper_two_link_parameters,
)
from rasmc.payload import Payload, attach_payload
from rasmc.regressor import Regressor
from rasmc.results import SimulationResult, load_result
from rasmc.robot import Robot, example_robot_names
from rasmc.robots import load_robot, project_robot_names, robot_path
from rasmc.scenario import load_scenario, run_scenario
from rasmc.simulation import Plant, PlantEvent, simulate
from rasmc.trajectories import (
    Constant,
    FourierSeries,
    MinimumJerk,
    Quintic,
    Reference,
    Sinusoid,
    check_limits,
)

__version__ = "0.1.0"

__all__ = [
    "ComputedTorque",
    "Constant",
    "Controller",
    "FourierSeries",
    "MinimumJerk",
    "Payload",
    "Quintic",
    "Reference",
    "Sinusoid",
    "attach_payload",
    "check_limits",
    "Parameterization",
    "Partition",
    "Plant",
    "PlantEvent",
    "RasmcError",
    "Regressor",
    "RobustAdaptiveSMC",
    "Robot",
    "SimulationResult",
    "__version__",
    "base_parameters",
    "example_robot_names",
    "full_parameters",
    "linear_parameters",
    "load_result",
    "load_robot",
    "load_scenario",
    "paper_two_link_parameters",
    "project_robot_names",
    "robot_path",
    "run_scenario",
    "simulate",
]
