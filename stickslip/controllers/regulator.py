"""Cai & Song's time-invariant smooth regulator, Eqs. (6)-(8), Theorem 1."""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..reference import RefSample
from ..robot import Terms
from .controller import Controller


def q_max(tau_max: np.ndarray, eps: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Theorem 1's bound on the steady-state error of each joint [rad], Eq. (8):

        q_max = ln(1 + 2 tau_max / eps) / (2 alpha)
    """
    tau_max, eps, alpha = (np.asarray(x, dtype=float) for x in (tau_max, eps, alpha))
    return np.log1p(2.0 * tau_max / eps) / (2.0 * alpha)


class CaiSongRegulator(Controller):
    """Smooth robust regulator, Eqs. (6)-(7):

        tau = G(q) - kv v - kp e - tau_ms tanh(alpha e),   tau_ms = tau_max + eps,

    with ``e = q - q_d`` (the paper puts the target at the origin). ``tau_max`` is the
    controller's knowledge of each joint's breakaway torque, which may differ from the
    plant's. With exact ``tau_max`` and ``G``, Theorem 1 bounds the final error by
    :func:`q_max` (Eq. 8).
    """

    name = "cai_song_regulator"
    uses_gravity = True
    params = (
        Param("kp", minimum=0.0, strict=True, doc="proportional gain Kp [N·m/rad], > 0"),
        Param("kv", minimum=0.0, strict=True, doc="derivative gain Kv [N·m·s/rad], > 0"),
        Param("eps", minimum=0.0, strict=True, doc="margin epsilon over tau_max [N·m], > 0"),
        Param("alpha", minimum=0.0, strict=True, doc="tanh sharpness alpha [1/rad], > 0"),
        Param("tau_max", doc="breakaway torque the controller assumes [N·m]"),
    )

    @property
    def tau_ms(self) -> np.ndarray:
        """``tau_max + eps`` of Eq. (7) [N·m]."""
        return self.p.tau_max + self.p.eps

    def q_max(self) -> np.ndarray:
        """Eq. (8) with this controller's parameters [rad]."""
        return q_max(self.p.tau_max, self.p.eps, self.p.alpha)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        e = q - ref.q
        gamma_non = self.tau_ms * np.tanh(self.p.alpha * e)  # Eq. (7)
        return self.gravity(terms) - self.p.kv * v - self.p.kp * e - gamma_non  # Eq. (6)
