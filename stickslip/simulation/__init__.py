"""Simulation of the closed loop with three ways to resolve stick/slip.

``event`` (the reference): exact events and coupled stiction; ``timestep``: fixed-step
velocity-level friction impulses in a box; ``karnopp``: the paper's RK4 with a
zero-velocity band. All return the same :class:`~stickslip.results.trajectory.Trajectory`.
"""

from .closed_loop import ClosedLoop
from .options import METHODS, SimulationOptions
from .recorder import Observer
from .batch import simulate_batch
from .simulator import simulate
from .stiction import held_dynamics, resolve_stuck_set, solve_box_lcp

__all__ = ["METHODS", "ClosedLoop", "Observer", "SimulationOptions", "held_dynamics",
           "resolve_stuck_set", "simulate", "simulate_batch", "solve_box_lcp"]
