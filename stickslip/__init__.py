"""stickslip: n-DOF robot arms with stick-slip joint friction, on Pinocchio.

The pieces, in the order data flows through them: :class:`Robot` (Pinocchio's M, C,
G), a friction model (:mod:`stickslip.friction`), a controller
(:mod:`stickslip.controllers`), :func:`simulate` with one of three stick/slip
methods, and the :class:`Trajectory` it returns. :class:`Scenario` reads the whole
experiment from a TOML file.
"""

__version__ = "0.1.0"

from . import metrics
from .batch_trajectory import BatchTrajectory
from .breakaway import Breakaway, measure_breakaway
from .controllers import CONTROLLERS, CaiSongRegulator, CaiSongTracking, Controller, make_controller
from .exceptions import (
    DivergenceError,
    OptionalDependencyError,
    OutputError,
    ParameterError,
    RunNotFoundError,
    SamplingWarning,
    ScenarioError,
    SimulationError,
    StickslipError,
    StickslipWarning,
    SweepError,
    UnknownNameError,
    URDFError,
    URDFNotFoundError,
    ViewerError,
)
from .friction import FRICTION_MODELS, Friction, make_friction
from .gravity_estimation import GravityEstimate, GravityRegressor, estimate_gravity
from .reference import REFERENCES, Quintic, Reference, RefSample, SetPoint, Sinusoid
from .robot import Robot, Terms
from .run_dir import RunRecord, read_run
from .runner import run_to_dir
from .scenario import Scenario
from .simulation import ClosedLoop, SimulationOptions, simulate
from .summary import summarize
from .sweeps import SweepResult, sweep
from .trajectory import Event, Trajectory

__all__ = [
    "BatchTrajectory", "Breakaway", "CONTROLLERS", "CaiSongRegulator", "CaiSongTracking",
    "ClosedLoop", "Controller", "DivergenceError", "Event", "FRICTION_MODELS", "Friction",
    "GravityEstimate", "GravityRegressor", "OptionalDependencyError", "OutputError",
    "ParameterError", "Quintic", "REFERENCES", "RefSample", "Reference", "Robot",
    "RunNotFoundError", "RunRecord", "SamplingWarning", "Scenario", "ScenarioError", "SetPoint",
    "SimulationError", "SimulationOptions", "Sinusoid", "StickslipError", "StickslipWarning",
    "SweepError", "SweepResult", "Terms", "Trajectory", "URDFError", "URDFNotFoundError",
    "UnknownNameError", "ViewerError", "__version__", "estimate_gravity", "make_controller",
    "make_friction", "measure_breakaway", "metrics", "read_run", "run_to_dir", "simulate",
    "summarize", "sweep",
]
