"""Desired joint motions: ``sample(t) -> (q_d, qdot_d, qddot_d)``.

The core ships the set-point; trajectories (point-to-point, sinusoids) live beside it
in this module's family. Values broadcast over a leading batch axis like the rest.
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import numpy as np

from .params import Param, joint_vector, resolve_params


class RefSample(NamedTuple):
    """The reference at one instant: positions [rad or m], velocities, accelerations."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


class Reference:
    """Base class: a desired joint trajectory.

    Class attributes:
        name: the scenario's ``[reference] type = ...``.
        params: declared parameters (validated once, values in ``self.p``).
        constant: the reference does not change with time (a set-point).
    """

    name: ClassVar[str] = ""
    params: ClassVar[tuple[Param, ...]] = ()
    constant: ClassVar[bool] = False

    def __init__(self, nv: int, joint_names: tuple[str, ...] = (), **values) -> None:
        self.nv, self.joint_names = nv, tuple(joint_names) or tuple(f"j{i}" for i in range(nv))
        self.values = resolve_params(f"reference '{self.name}'", self.params, values)
        self.setup()

    def setup(self) -> None:
        """Convert and check the parameter values; override in subclasses."""

    def vector(self, name: str) -> np.ndarray:
        """Parameter ``name`` as a length-``nv`` vector (a scalar broadcasts)."""
        return joint_vector(f"reference '{self.name}'", name, self.values[name], self.nv,
                            self.joint_names)

    def sample(self, t: float) -> RefSample:
        raise NotImplementedError


class SetPoint(Reference):
    """A constant target ``q_d`` with zero velocity and acceleration (the paper's origin)."""

    name = "setpoint"
    params = (Param("q", default=0.0, minimum=None, doc="target joint positions"),)
    constant = True

    def setup(self) -> None:
        self.q = self.vector("q")
        zero = np.zeros(self.nv)
        self._sample = RefSample(self.q, zero, zero)

    def sample(self, t: float) -> RefSample:
        return self._sample


REFERENCES: dict[str, type[Reference]] = {cls.name: cls for cls in (SetPoint,)}
