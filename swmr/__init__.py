"""swmr: dynamics of suspended wheeled mobile robots with manipulator arms, on Pinocchio.

Start with ``swmr.simulate.simulate(Scenario.paper())`` (the paper's benchmark), or
:func:`build_robot` (the robot of :data:`PAPER` by default) for the model alone.
"""

from swmr.errors import (
    EquilibriumNotFound,
    InputFileError,
    ParameterError,
    PhysicallyInvalid,
    ResultFileError,
    SimulationDiverged,
    SimulationInterrupted,
    StabilityUndefined,
    StepTooLarge,
    SwmrError,
    UnknownNameError,
    ViewerError,
)
from swmr.maneuver import Scenario
from swmr.model import Robot, build_robot, urdf_string, write_urdf
from swmr.params import (
    PAPER,
    WHEEL_NAMES,
    ArmParams,
    BaseParams,
    JointType,
    RobotParams,
    SuspensionParams,
    TireParams,
    WheelParams,
    puma_arm,
    with_value,
)

from swmr.result import Result
from swmr.batch import simulate_many
from swmr.closed_form import WrenchEvaluator
from swmr.urdf_arm import ArmSpec
from swmr.urdf_base import BaseSpec

__version__ = "0.1.0"

__all__ = [
    "PAPER",
    "WHEEL_NAMES",
    "WrenchEvaluator",
    "ArmParams",
    "ArmSpec",
    "BaseParams",
    "BaseSpec",
    "EquilibriumNotFound",
    "InputFileError",
    "JointType",
    "ParameterError",
    "PhysicallyInvalid",
    "ResultFileError",
    "Result",
    "Robot",
    "RobotParams",
    "Scenario",
    "SimulationDiverged",
    "SimulationInterrupted",
    "StabilityUndefined",
    "StepTooLarge",
    "SuspensionParams",
    "SwmrError",
    "TireParams",
    "UnknownNameError",
    "ViewerError",
    "WheelParams",
    "build_robot",
    "puma_arm",
    "simulate_many",
    "urdf_string",
    "with_value",
    "write_urdf",
]
