"""No friction at all, for reference runs."""

from __future__ import annotations

import numpy as np

from .friction import Friction


class NoFriction(Friction):
    """Frictionless joints: ``tau_slip = 0``, ``tau_max = 0``."""

    name = "none"
    smooth = True

    def tau_slip(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(v))

    def tau_max(self, q: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(q))

    def slip_torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(v))
