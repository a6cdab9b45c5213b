"""PID with integrator clamping: the classic baseline that hunts under stiction."""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..reference import RefSample
from ..robot import Terms
from .controller import Controller


class PID(Controller):
    """PID on the joint error with a clamped integrator (anti-windup):

        tau   = -kp e - kv (v - qdot_d) - sat(ki z),     e = q - q_d,
        dz/dt = e, except while |ki z_i| >= i_max_i and e_i pushes z_i further out,

    with ``sat`` clipping each joint's integral torque to ``[-i_max, i_max]``. The
    integral state ``z`` [rad·s] (one per joint, zero at the start) is integrated by the
    simulator: continuously with the plant in ``event`` and ``karnopp``, by explicit
    Euler at ``dt`` in ``timestep``. There is no gravity term: the integrator is what
    removes a constant load. Against stiction it makes the joint hunt: stuck off
    target, the integral grows until breakaway, the joint overshoots and sticks again.

    ``i_max`` [N·m] is the anti-windup limit; leave it unset (``None``) for an
    unlimited integrator.
    """

    name = "pid"
    params = (
        Param("kp", doc="proportional gain [N·m/rad]"),
        Param("kv", doc="derivative gain [N·m·s/rad]"),
        Param("ki", doc="integral gain [N·m/(rad·s)]"),
        Param("i_max", default=None,
              doc="anti-windup limit on |ki z| per joint [N·m]; None for no limit"),
    )
    n_state = 1
    stiffness, damping = "kp", "kv"

    def integral_torque(self, state: np.ndarray) -> np.ndarray:
        """``sat(ki z)`` [N·m], shape of ``state``."""
        torque = self.p.ki * state
        if self.p.i_max is None:
            return torque
        return np.clip(torque, -self.p.i_max, self.p.i_max)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        z = np.zeros_like(q) if state is None else state
        return -self.p.kp * (q - ref.q) - self.p.kv * (v - ref.v) - self.integral_torque(z)

    def state_derivative(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample,
                         state: np.ndarray) -> np.ndarray:
        e = q - ref.q
        if self.p.i_max is None:
            return e
        saturated = np.abs(self.p.ki * state) >= self.p.i_max
        return np.where(saturated & (state * e > 0.0), 0.0, e)
