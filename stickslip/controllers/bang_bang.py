"""Bang-bang (relay) stiction compensation: the alpha -> infinity limit of Eq. (7)."""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..reference import RefSample
from ..robot import Terms
from .controller import Controller


class BangBang(Controller):
    """PD + gravity with a relay on the position error (Remark 2 and Fig. 4 of the paper):

        tau = G(q) - kp e - kv (v - qdot_d) - tau_ms sgn(e),   tau_ms = tau_max + eps,

    ``e = q - q_d``, ``sgn(0) = 0``. It is Eq. (6) with ``tanh(alpha e)`` replaced by its
    limit ``sgn(e)`` as ``alpha -> infinity``: the switching compensators of the
    Southward et al. (1991) family. Off target the relay always exceeds the breakaway
    torque, so no joint can stick with ``e != 0``; the price is a torque that switches
    by ``2 tau_ms`` each time a joint crosses its target (chattering under sampled
    control or with any delay).

    Under continuous (analog) control the ideal relay makes the stick/slip events
    accumulate at the target (a Zeno sequence), which no event-driven integrator can
    follow; simulate it with ``timestep`` or ``karnopp``, or with ``event`` and a
    ``control_dt`` (a sampled relay), the way it would run on a digital controller.
    """

    name = "bang_bang"
    params = (
        Param("kp", doc="proportional gain [N·m/rad]"),
        Param("kv", doc="derivative gain [N·m·s/rad]"),
        Param("eps", doc="margin epsilon over tau_max [N·m], >= 0"),
        Param("tau_max", doc="breakaway torque the controller assumes [N·m]"),
    )
    uses_gravity = True
    continuous = False
    stiffness, damping = "kp", "kv"
    batches = True

    @property
    def tau_ms(self) -> np.ndarray:
        """Relay amplitude ``tau_max + eps`` [N·m]."""
        return self.p.tau_max + self.p.eps

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        e = q - ref.q
        return (self.gravity(terms) - self.p.kp * e - self.p.kv * (v - ref.v)
                - self.tau_ms * np.sign(e))
