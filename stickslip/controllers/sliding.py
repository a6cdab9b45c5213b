"""The sliding-variable controllers' shared part: Eqs. (29)-(36) and the bound of Eq. (B1).

Cai & Song's tracking controller (Eq. 35) and the two switching baselines it is compared
with differ only in the function ``s(r)`` that turns the sliding variable into a
robust correction:

    tau = Mhat(q) a_r + Chat(q, qdot) v_r + Ghat(q) - kd r - rho0 s(t, r)       (35), (36)

with (the paper writes ``v, vdot`` for ``v_r, a_r``; here ``v`` is the joint velocity)

    e   = q - q_d,  edot = qdot - qdot_d                                        (29), (30)
    v_r = qdot_d - lam e,   a_r = qddot_d - lam edot                            (31), (32)
    r   = qdot - v_r = edot + lam e                                             (33)

``Mhat, Chat, Ghat`` come from the controller's nominal model (Pinocchio on another URDF
or on scaled link masses, ``nominal_robot`` / ``nominal_masses``), and ``rho0`` bounds
the uncertainty ``||Mtilde a_r + Ctilde v_r + Gtilde + Gamma_fric||`` (Appendix B):

    rho0 = beta1 ||a_r|| + beta2 ||qdot|| ||v_r|| + beta3 + xi1,                (B1)
    xi1  = xi0 + xi_v ||qdot|| + xi_q ||q|| + xi_qv ||q|| ||qdot||.

Interpretation of Table V (garbled in the paper's text). Table V prints
``xi1' = 1.3 + 1.1 ||q||``. Eq. (B7) defines ``xi1(q, qdot) = k4 ||Gamma_fric||``, a bound
on the friction, and the paragraph after it writes ``xi1 = xi1' |qdot|`` for viscous
friction; a friction bound grows with speed, not with position. With Table IV, Case 2's
slip friction is at most ``(1.05 + 0.2 |qdot_1|, 0.71 + 0.1 |qdot_2|)`` N·m, whose norm
is below ``1.3 + 1.1 ||qdot||`` (``sqrt(1.05^2 + 0.71^2) = 1.27``). We therefore read
the entry as ``xi1 = 1.3 + 1.1 ||qdot||`` (``xi0 = 1.3, xi_v = 1.1``); the literal
reading is ``xi0 = 1.3, xi_q = 1.1``, and Appendix B's product ``xi1 = xi1' ||qdot||`` with
Table V's ``xi1'`` is ``xi_v = 1.3, xi_qv = 1.1``; all three can be given (the shipped
``case2.toml`` uses the first; ``stickslip paper case2`` runs the other two beside it).
(The holding torque of a
stuck joint can reach the breakaway bound of Eq. 47, ``(1.2, 0.9)`` N·m, norm 1.5, above
1.3; ``beta3 = 20`` dominates ``rho0`` in Case 2 and covers it either way.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np

from ..params import Param
from ..reference import RefSample
from ..robot import Terms
from .controller import Controller

if TYPE_CHECKING:  # a type only: controllers never import the results back
    from ..results import Trajectory


class Sliding(NamedTuple):
    """The sliding quantities at one instant (Eqs. 29-33), each of shape (nv,).

    Attributes:
        e: position error ``q - q_d`` [rad].
        edot: velocity error ``qdot - qdot_d`` [rad/s].
        v_r: reference velocity ``qdot_d - lam e`` [rad/s] (the paper's ``v``).
        a_r: reference acceleration ``qddot_d - lam edot`` [rad/s^2] (the paper's ``vdot``).
        r: sliding variable ``edot + lam e`` [rad/s].
    """

    e: np.ndarray
    edot: np.ndarray
    v_r: np.ndarray
    a_r: np.ndarray
    r: np.ndarray


SLIDING_PARAMS = (
    Param("lam", minimum=0.0, strict=True, doc="Lambda, sliding-surface slope [1/s], > 0"),
    Param("kd", minimum=0.0, strict=True, doc="K_D0, linear feedback on r [N·m·s/rad], > 0"),
    Param("beta1", kind="scalar", doc="rho0 coefficient of ||a_r|| [N·m·s^2/rad] (B1, B4)"),
    Param("beta2", kind="scalar", doc="rho0 coefficient of ||qdot|| ||v_r|| [N·m·s^2/rad^2] "
          "(B1, B5)"),
    Param("beta3", kind="scalar", doc="rho0 constant for the gravity error [N·m] (B1, B6)"),
    Param("xi0", default=0.0, kind="scalar", doc="friction bound xi1, constant part [N·m] (B7)"),
    Param("xi_v", default=0.0, kind="scalar",
          doc="friction bound xi1, coefficient of ||qdot|| [N·m·s/rad] (B7)"),
    Param("xi_q", default=0.0, kind="scalar",
          doc="friction bound xi1, coefficient of ||q|| [N·m/rad] (Table V read literally)"),
    Param("xi_qv", default=0.0, kind="scalar",
          doc="friction bound xi1, coefficient of ||q|| ||qdot|| [N·m·s/rad^2] (Appendix B's "
              "product xi1 = xi1' ||qdot||)"),
)


class SlidingController(Controller):
    """Base of the controllers of Eq. (35): ``ff - kd r - rho0 s(t, r)``.

    Subclasses set ``name`` and implement :meth:`switching`, the per-joint function
    ``s(t, r)`` in ``[-1, 1]``.
    """

    params: ClassVar[tuple[Param, ...]] = SLIDING_PARAMS
    uses_gravity = True  # Ghat in Eq. (36), or an Appendix-A estimate

    def linear_gains(self) -> tuple[np.ndarray, np.ndarray, str]:
        """``kd r = kd (edot + lam e)``: stiffness ``kd lam``, damping ``kd`` (Eq. 33)."""
        return self.p.kd * self.p.lam, self.p.kd, "kd*lam"

    def sliding(self, q: np.ndarray, v: np.ndarray, ref: RefSample) -> Sliding:
        """The sliding quantities of Eqs. (29)-(33) at ``(q, v)`` against ``ref``."""
        lam = self.p.lam
        e = q - ref.q  # (29)
        edot = v - ref.v  # (30)
        v_r = ref.v - lam * e  # (31)
        a_r = ref.a - lam * edot  # (32)
        return Sliding(e, edot, v_r, a_r, edot + lam * e)  # (33)

    def feedforward(self, terms: Terms, s: Sliding) -> np.ndarray:
        """``Gamma_ff = Mhat a_r + Chat v_r + Ghat`` of Eq. (36), from the nominal model [N·m]."""
        nominal = self.model_terms(terms)
        return nominal.M @ s.a_r + nominal.C @ s.v_r + self.gravity(terms)

    def rho0(self, q: np.ndarray, v: np.ndarray, s: Sliding) -> np.ndarray:
        """The uncertainty bound of Eq. (B1) [N·m], shape () (or (B,) for batched input)."""
        p = self.p
        speed = np.linalg.norm(v, axis=-1)
        size = np.linalg.norm(q, axis=-1)
        xi1 = p.xi0 + p.xi_v * speed + p.xi_q * size + p.xi_qv * size * speed
        return (p.beta1 * np.linalg.norm(s.a_r, axis=-1)
                + p.beta2 * speed * np.linalg.norm(s.v_r, axis=-1) + p.beta3 + xi1)

    def switching(self, t: float, r: np.ndarray) -> np.ndarray:
        """The robust term's shape ``s(t, r)`` in ``[-1, 1]``, shape of ``r``."""
        raise NotImplementedError

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        s = self.sliding(q, v, ref)
        rho0 = np.expand_dims(self.rho0(q, v, s), -1)
        return self.feedforward(terms, s) - self.p.kd * s.r - rho0 * self.switching(t, s.r)

    # ------------------------------------------------------------- analysis
    def sliding_variable(self, traj: Trajectory) -> np.ndarray:
        """The sliding variable ``r = edot + lam e`` along a run [rad/s], shape (N, nv).

        Uses the recorded reference ``q_ref, v_ref`` (Eq. 33).
        """
        return (traj.v - traj.v_ref) + self.p.lam * (traj.q - traj.q_ref)
