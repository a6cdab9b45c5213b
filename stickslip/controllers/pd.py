"""PD and PD + gravity compensation, the baselines every other controller is judged against."""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..reference import RefSample
from ..robot import Terms
from .controller import Controller

KP = Param("kp", doc="proportional gain [N·m/rad]")
KV = Param("kv", doc="derivative gain [N·m·s/rad]")


class PD(Controller):
    """``tau = -kp (q - q_d) - kv (v - qdot_d)``; with a set-point, ``-kp e - kv v``."""

    name = "pd"
    params = (KP, KV)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        return -self.p.kp * (q - ref.q) - self.p.kv * (v - ref.v)


class PDGravity(PD):
    """PD plus gravity compensation from the controller's model (Eq. 6 without Eq. 7):

        tau = G(q) - kp (q - q_d) - kv (v - qdot_d)
    """

    name = "pd_gravity"
    uses_gravity = True

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        return self.gravity(terms) + super().compute(t, q, v, ref, terms)
