"""The closed loop: plant (robot + friction), controller and reference, bound together.

The three integration methods share this object: it knows the state layout and
evaluates the controller once per call, on a shared per-step cache of the plant's
dynamics terms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..controllers.controller import Controller
from ..exceptions import SimulationError
from ..friction.friction import Friction, StatefulFriction
from ..reference import Reference, RefSample
from ..robot import Robot, Terms


@dataclass
class ClosedLoop:
    """Everything a simulation integrates.

    Attributes:
        robot: the plant.
        friction: the plant's joint friction (bound to the robot).
        controller: the controller (bound to the robot).
        reference: the desired motion.
    """

    robot: Robot
    friction: Friction
    controller: Controller
    reference: Reference

    def __post_init__(self) -> None:
        self.nv = self.robot.nv
        self.nz = self.friction.n_state * self.nv
        self.nc = self.controller.n_state * self.nv

    @property
    def stateful(self) -> bool:
        """The friction has internal state (LuGre): integrate it, do not resolve stick/slip."""
        return isinstance(self.friction, StatefulFriction)

    @property
    def set_valued(self) -> bool:
        """The friction has stiction, so stick/slip must be resolved."""
        return not (self.stateful or self.friction.smooth)

    def initial_extra(self) -> tuple[np.ndarray, np.ndarray]:
        """Initial friction state ``z`` and controller state."""
        z = (self.friction.initial_state(self.nv) if self.stateful  # type: ignore[attr-defined]
             else np.zeros(0))
        return z, self.controller.initial_state(self.nv)

    def control(self, t: float, q: np.ndarray, v: np.ndarray, terms: Terms,
                xc: np.ndarray) -> tuple[np.ndarray, RefSample]:
        """Controller torque [N·m] and the reference at ``t``."""
        ref = self.reference.sample(t)
        tau = np.asarray(self.controller.compute(t, q, v, ref, terms, xc if self.nc else None),
                         dtype=float)
        if tau.shape != np.shape(q):  # (nv,), or (B, nv) for a batch (simulation.batch)
            raise SimulationError(
                f"controller '{self.controller.name}' returned torques of shape {tau.shape}, "
                f"expected ({self.nv},) (batched parameters need one simulation per copy)")
        return tau, ref

    def controller_rate(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample,
                        xc: np.ndarray) -> np.ndarray:
        if not self.nc:
            return np.zeros(0)
        return self.controller.state_derivative(t, q, v, ref, xc)
