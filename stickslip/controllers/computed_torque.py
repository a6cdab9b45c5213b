"""Computed torque (inverse dynamics) control with the controller's nominal model."""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..reference import RefSample
from ..robot import Terms
from .controller import Controller


class ComputedTorque(Controller):
    """Feedback linearisation with the nominal model ``M^, C^, G^``:

        tau = M^(q) (qddot_d - kp e - kv edot) + C^(q, v) v + G^(q),
        e = q - q_d,   edot = v - qdot_d,

    evaluated as one RNEA of the nominal model at ``(q, v, qddot_d - kp e - kv edot)``.
    With an exact model and no friction every joint's error obeys
    ``eddot + kv edot + kp e = 0``, whatever the arm. Friction is not compensated.
    The gains are per unit inertia: ``kp`` [1/s^2], ``kv`` [1/s]. A ``gravity_model``
    (e.g. the Appendix A estimate) replaces ``G^``.
    """

    name = "computed_torque"
    params = (
        Param("kp", doc="proportional gain of the error dynamics [1/s^2]"),
        Param("kv", doc="derivative gain of the error dynamics [1/s]"),
    )
    uses_gravity = True
    stiffness, damping = "kp", "kv"  # of the error dynamics, read as torque gains

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        a_cmd = ref.a - self.p.kp * (q - ref.q) - self.p.kv * (v - ref.v)
        model = self.model if self.model is not None else terms.robot
        tau = model.rnea(q, v, np.asarray(a_cmd, dtype=float))
        if self.gravity_model is not None:
            tau = tau - self.model_terms(terms).G + self.gravity(terms)
        return tau
