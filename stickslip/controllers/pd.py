"""PD and PD + gravity compensation, the baselines every other controller is judged against."""

from __future__ import annotations

from ..params import Param
from .controller import Controller

KP = Param("kp", doc="proportional gain [N·m/rad]")
KV = Param("kv", doc="derivative gain [N·m·s/rad]")


class PD(Controller):
    """``tau = -kp (q - q_d) - kv (v - qdot_d)``; with a set-point, ``-kp e - kv v``."""

    name = "pd"
    params = (KP, KV)
    stiffness, damping = "kp", "kv"
    batches = True

    @staticmethod
    def law(q, v, q_ref, v_ref, kp, kv):  # type: ignore[no-untyped-def]
        return -kp * (q - q_ref) - kv * (v - v_ref)


class PDGravity(PD):
    """PD plus gravity compensation from the controller's model (Eq. 6 without Eq. 7):

        tau = G(q) - kp (q - q_d) - kv (v - qdot_d)
    """

    name = "pd_gravity"
    uses_gravity = True  # G(q) + the law of PD
