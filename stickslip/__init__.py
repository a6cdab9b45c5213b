"""stickslip: n-DOF robot arms with stick-slip joint friction, on Pinocchio.

The pieces, in the order data flows through them: :class:`Robot` (Pinocchio's M, C,
G), a friction model (:mod:`stickslip.friction`), a controller
(:mod:`stickslip.controllers`), :func:`simulate` with one of three stick/slip
methods, and the :class:`Trajectory` it returns. :class:`Scenario` reads the whole
experiment from a TOML file.
"""

__version__ = "0.1.0"

from .batch_trajectory import BatchTrajectory
from .controllers import CONTROLLERS, Controller, make_controller
from .exceptions import (
    DivergenceError,
    OptionalDependencyError,
    ParameterError,
    ScenarioError,
    SimulationError,
    StickslipError,
    UnknownNameError,
    URDFError,
    URDFNotFoundError,
)
from .friction import FRICTION_MODELS, Friction, make_friction
from .reference import REFERENCES, Reference, RefSample, SetPoint
from .robot import Robot, Terms
from .runner import run_to_dir
from .scenario import Scenario
from .simulation import ClosedLoop, SimulationOptions, simulate
from .summary import summarize
from .trajectory import Event, Trajectory

__all__ = [
    "BatchTrajectory",
    "CONTROLLERS", "ClosedLoop", "Controller", "DivergenceError", "Event", "FRICTION_MODELS",
    "Friction", "OptionalDependencyError", "ParameterError", "REFERENCES", "RefSample",
    "Reference", "Robot", "Scenario", "ScenarioError", "SetPoint", "SimulationError",
    "SimulationOptions", "StickslipError", "Terms", "Trajectory", "URDFError",
    "URDFNotFoundError", "UnknownNameError", "__version__", "make_controller", "make_friction",
    "run_to_dir", "simulate", "summarize",
]
