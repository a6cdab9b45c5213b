"""Exponential (Stribeck-like) slip models: Table I and Eq. (46) of Cai & Song."""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..params import Param
from .friction import Friction


class Exponential(Friction):
    """Exponential model (Table I).

        tau_slip = tau_max - tau_a (1 - exp(-|v| / qdot0)),   breakaway tau_max,

    so friction falls from ``tau_max`` at rest towards ``tau_max - tau_a`` at speed.
    """

    name = "exponential"
    params = (
        Param("tau_max", doc="maximum static torque [N·m]"),
        Param("tau_a", doc="drop of friction from rest to high speed [N·m], <= tau_max"),
        Param("qdot0", minimum=0.0, strict=True, doc="decay velocity [rad/s], > 0"),
    )

    def validate(self) -> None:
        if np.any(self.p.tau_a > self.p.tau_max):
            raise ParameterError(
                f"friction '{self.name}': 'tau_a' ({self.p.tau_a.tolist()}) must not exceed "
                f"'tau_max' ({self.p.tau_max.tolist()}), or slip friction turns negative"
            )

    @staticmethod
    def law(q, v, tau_max, tau_a, qdot0):  # type: ignore[no-untyped-def]
        return tau_max - tau_a * (1.0 - np.exp(-np.abs(v) / qdot0)), tau_max


class ExponentialViscous(Exponential):
    """Exponential plus viscous model, Eq. (46), used in Case 1 (Table II).

        tau_slip = tau_max - tau_a (1 - exp(-|v| / qdot0)) + k_v |v|
    """

    name = "exponential_viscous"
    params = Exponential.params + (Param("k_v", doc="viscous coefficient [N·m·s/rad]"),)

    @staticmethod
    def law(q, v, tau_max, tau_a, qdot0, k_v):  # type: ignore[no-untyped-def]
        speed = np.abs(v)
        return tau_max - tau_a * (1.0 - np.exp(-speed / qdot0)) + k_v * speed, tau_max
