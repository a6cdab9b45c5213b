"""A Stribeck curve: Coulomb + exponential Stribeck dip + viscous (Armstrong-Hélouvry 1991)."""

from __future__ import annotations

import numpy as np

from ..params import Param
from .coulomb import _check_not_below
from .friction import Friction


class Stribeck(Friction):
    """Stribeck friction with breakaway ``tau_max`` (the static level).

        tau_slip = a + (tau_max - a) exp(-(|v| / qdot_s)^delta) + b |v|

    ``delta = 2`` gives the Gaussian Stribeck curve, ``delta = 1`` the exponential
    model of Table I.
    """

    name = "stribeck"
    params = (
        Param("a", doc="Coulomb level at high speed [N·m]"),
        Param("tau_max", doc="static (breakaway) torque [N·m], >= a"),
        Param("qdot_s", minimum=0.0, strict=True, doc="Stribeck velocity [rad/s], > 0"),
        Param("delta", default=2.0, minimum=0.0, strict=True, doc="shape exponent, > 0"),
        Param("b", default=0.0, doc="viscous coefficient [N·m·s/rad]"),
    )

    def validate(self) -> None:
        _check_not_below(self.name, self.p.tau_max, self.p.a)

    @staticmethod
    def law(q, v, a, tau_max, qdot_s, delta, b):  # type: ignore[no-untyped-def]
        speed = np.abs(v)
        dip = np.exp(-((speed / qdot_s) ** delta))
        return a + (tau_max - a) * dip + b * speed, tau_max
