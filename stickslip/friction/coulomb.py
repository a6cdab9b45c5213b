"""Stiction/Coulomb and stiction + Coulomb + viscous models (Table I of Cai & Song)."""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..law import select
from ..params import Param
from .friction import Friction

_A = Param("a", doc="Coulomb (slip) friction torque [N·m]")
_TAU_MAX = Param("tau_max", default=None,
                 doc="breakaway torque [N·m]; defaults to the Coulomb level a")


class Coulomb(Friction):
    """Stiction/Coulomb model (Table I): ``tau_slip = a``, breakaway ``tau_max`` (>= a)."""

    name = "coulomb"
    params = (_A, _TAU_MAX)

    def validate(self) -> None:
        if self.p.tau_max is not None:
            _check_not_below(self.name, self.p.tau_max, self.p.a)

    @staticmethod
    def law(q, v, a, tau_max):  # type: ignore[no-untyped-def]
        return a, _breakaway(a, tau_max)


class CoulombViscous(Coulomb):
    """Stiction + Coulomb + viscous model (Table I): ``tau_slip = a + b |v|``."""

    name = "coulomb_viscous"
    params = (_A, Param("b", doc="viscous coefficient [N·m·s/rad]"), _TAU_MAX)

    @staticmethod
    def law(q, v, a, b, tau_max):  # type: ignore[no-untyped-def]
        return a + b * np.abs(v), _breakaway(a, tau_max)


def _breakaway(a, tau_max):  # type: ignore[no-untyped-def]
    """``tau_max`` if given, else the Coulomb level ``a`` (Table I)."""
    return select(np.isnan(tau_max), a, tau_max)


def _check_not_below(model: str, tau_max: np.ndarray, level: np.ndarray) -> None:
    """Stiction below the slip level would let a stuck joint hold less than it slides."""
    if np.any(tau_max < level):
        raise ParameterError(
            f"friction '{model}': 'tau_max' ({np.asarray(tau_max).tolist()}) must not be "
            f"below the Coulomb level 'a' ({np.asarray(level).tolist()})"
        )
