"""Switching baselines on the sliding variable: sign (chatters) and boundary layer.

Both share Eq. (36)'s feedforward, the sliding variable ``r`` of Eq. (33) and the bound
``rho0`` of Eq. (B1) with :class:`~stickslip.controllers.tracking.CaiSongTracking`;
only the robust term differs (Remark 2 and Fig. 4 of the paper: the bang-bang
compensator is the limit ``a -> inf`` of ``tanh(a r)``, the boundary layer its
linear approximation).
"""

from __future__ import annotations

import numpy as np

from ..params import Param
from .sliding import SLIDING_PARAMS, SlidingController


class SlidingMode(SlidingController):
    """Classical sliding-mode control, the bang-bang compensator:

        tau = Mhat a_r + Chat v_r + Ghat - kd r - rho0 sgn(r).

    The torque jumps by ``2 rho0`` whenever ``r`` crosses zero: it chatters.
    """

    name = "sliding_mode"
    continuous = False  # sign(r): the event method needs control_dt

    def switching(self, t: float, r: np.ndarray) -> np.ndarray:
        return np.sign(r)


class BoundaryLayer(SlidingController):
    """Sliding-mode control with a boundary layer (the paper's "continuous type"):

        tau = Mhat a_r + Chat v_r + Ghat - kd r - rho0 sat(r / phi),
        sat(x) = min(1, max(-1, x)).

    ``phi = 1/a`` gives the linear approximation of ``tanh(a r)`` at ``r = 0``.
    """

    name = "boundary_layer"
    params = SLIDING_PARAMS + (
        Param("phi", minimum=0.0, strict=True, doc="boundary-layer width [rad/s], > 0"),
    )

    def switching(self, t: float, r: np.ndarray) -> np.ndarray:
        return np.clip(r / self.p.phi, -1.0, 1.0)
