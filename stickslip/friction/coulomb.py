"""Stiction/Coulomb and stiction + Coulomb + viscous models (Table I of Cai & Song)."""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..params import Param
from .friction import Friction, constant

_A = Param("a", doc="Coulomb (slip) friction torque [N·m]")
_TAU_MAX = Param("tau_max", default=None,
                 doc="breakaway torque [N·m]; defaults to the Coulomb level a")


class Coulomb(Friction):
    """Stiction/Coulomb model (Table I): ``tau_slip = a``, breakaway ``tau_max`` (>= a)."""

    name = "coulomb"
    params = (_A, _TAU_MAX)

    def validate(self) -> None:
        if self.p.tau_max is None:
            self._breakaway = self.p.a
        else:
            self._breakaway = self.p.tau_max
            _check_not_below(self.name, self.p.tau_max, self.p.a)

    def tau_slip(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return constant(self.p.a, v)

    def tau_max(self, q: np.ndarray) -> np.ndarray:
        return constant(self._breakaway, q)


class CoulombViscous(Coulomb):
    """Stiction + Coulomb + viscous model (Table I): ``tau_slip = a + b |v|``."""

    name = "coulomb_viscous"
    params = (_A, Param("b", doc="viscous coefficient [N·m·s/rad]"), _TAU_MAX)

    def tau_slip(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.p.a + self.p.b * np.abs(v)


def _check_not_below(model: str, tau_max: np.ndarray, level: np.ndarray) -> None:
    """Stiction below the slip level would let a stuck joint hold less than it slides."""
    if np.any(tau_max < level):
        raise ParameterError(
            f"friction '{model}': 'tau_max' ({np.asarray(tau_max).tolist()}) must not be "
            f"below the Coulomb level 'a' ({np.asarray(level).tolist()})"
        )
