"""Per-step cache of a robot's dynamics terms: each of M, G, nle, C computed at most once."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .robot import Robot


class Terms:
    """Dynamics terms of one robot at one state, each computed at most once.

    The simulator builds one per evaluation and hands it to the controller and the
    stick/slip resolution, so that Pinocchio runs once per quantity and step.

    Attributes:
        robot: the robot these terms belong to.
        q: joint positions, shape (nq,).
        v: joint velocities, shape (nv,).
    """

    __slots__ = ("robot", "q", "v", "_M", "_G", "_nle", "_C")

    def __init__(self, robot: Robot, q: np.ndarray, v: np.ndarray) -> None:
        self.robot, self.q, self.v = robot, q, v
        self._M = self._G = self._nle = self._C = None

    @property
    def M(self) -> np.ndarray:
        if self._M is None:
            self._M = self.robot.M(self.q)
        return self._M

    @property
    def G(self) -> np.ndarray:
        if self._G is None:
            self._G = self.robot.G(self.q)
        return self._G

    @property
    def nle(self) -> np.ndarray:
        if self._nle is None:
            self._nle = self.robot.nle(self.q, self.v)
        return self._nle

    @property
    def C(self) -> np.ndarray:
        if self._C is None:
            self._C = self.robot.C(self.q, self.v)
        return self._C

    def for_robot(self, robot: Robot) -> Terms:
        """These terms if ``robot`` is this robot, else fresh terms of ``robot`` (nominal)."""
        return self if robot is self.robot else Terms(robot, self.q, self.v)
