"""Cai & Song's time-varying smooth robust tracking controller, Eq. (35), Theorem 2."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..params import Param
from .sliding import SLIDING_PARAMS, SlidingController


class CaiSongTracking(SlidingController):
    """Smooth robust tracking controller, Eqs. (35)-(36):

        tau = Mhat a_r + Chat v_r + Ghat - kd r - rho0 tanh((a + b t) r),

    with the sliding quantities of Eqs. (29)-(33) and ``rho0`` of Eq. (B1) (see
    :mod:`stickslip.controllers.sliding`, which also states how Table V's garbled
    ``xi1`` is read). The nominal model ``Mhat, Chat, Ghat`` is the controller's own
    (``nominal_robot`` / ``nominal_masses``); the friction is unknown to it beyond the
    bound ``xi1``. Theorem 2: ``r`` enters the ball ``|r_i| <= gamma0(t)`` of Eq. (42),
    whose radius shrinks like ``1/(a + b t)``, so ``r -> 0``.

    The gain ``rho0 (a + b t)`` on small ``r`` grows without bound: the closed loop
    is stiff and grows stiffer (see the README for the integrator to use).
    """

    name = "cai_song_tracking"
    params: ClassVar[tuple[Param, ...]] = SLIDING_PARAMS + (
        Param("a", minimum=0.0, strict=True, doc="tanh sharpness at t = 0 [s/rad], > 0"),
        Param("b", minimum=0.0, doc="growth of the sharpness [1/rad] (b t in s/rad), >= 0; "
              "b = 0 is Remark 3's variant"),
    )

    def sharpness(self, t: float) -> np.ndarray:
        """``a + b t`` [s/rad]."""
        return self.p.a + self.p.b * t

    def switching(self, t: float, r: np.ndarray) -> np.ndarray:
        return np.tanh(self.sharpness(t) * r)

    def gamma0(self, t: float, alpha0: float) -> np.ndarray:
        """Radius of the ball ``r`` converges to, Eq. (42) [rad/s]:

            gamma0 = ln((1 + alpha0) / (1 - alpha0)) / (2 (a + b t)),

        for ``alpha0 = ||omega0|| / rho0`` in ``[0, 1)`` (B2).
        """
        return np.arctanh(alpha0) / self.sharpness(t)


class CaiSongTrackingPractical(CaiSongTracking):
    """Remark 3's variant of Eq. (35) without the ``b t`` term:

        tau = Mhat a_r + Chat v_r + Ghat - kd r - rho0 tanh(a r).

    Time-invariant; only practical stability (``r`` stays in a ball of fixed radius
    ``gamma0 = atanh(alpha0) / a``).
    """

    name = "cai_song_tracking_practical"
    params: ClassVar[tuple[Param, ...]] = SLIDING_PARAMS + (CaiSongTracking.params[-2],)

    def sharpness(self, t: float) -> np.ndarray:
        return self.p.a
