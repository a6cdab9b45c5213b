"""Simulation of the closed loop with three ways to resolve stick/slip.

``event`` (the reference): exact events and coupled stiction; ``timestep``: fixed-step
velocity-level friction impulses in a box; ``karnopp``: the paper's RK4 with a
zero-velocity band. All return the same :class:`~stickslip.results.trajectory.Trajectory`;
they implement :class:`~.method.Method` and are found in :data:`METHODS`; :func:`plan`
says which loop runs and why not the faster one.
"""

from .batch import simulate_batch
from .closed_loop import ClosedLoop
from .method import Method
from .options import METHODS, SimulationOptions
from .plan import Plan, plan
from .recorder import Observer
from .simulator import simulate
from .stiction import held_dynamics, resolve_stuck_set, solve_box_lcp

__all__ = ["METHODS", "ClosedLoop", "Method", "Observer", "Plan", "SimulationOptions",
           "held_dynamics", "plan", "resolve_stuck_set", "simulate", "simulate_batch",
           "solve_box_lcp"]
