"""Theorem 2 along a run: the quantities of Eqs. (38)-(45) and (B2) on a recorded trajectory.

For the tracking controller of Eq. (35) the proof of Theorem 2 writes the closed loop as

    M rdot + C r + K_D0 r = -rho0 tanh((a + b t) r) + omega0,                    (38)
    omega0 = Mtilde vdot + Ctilde v + Gtilde + Gamma_fric,                        (B3)

and needs ``rho0 > ||omega0||`` (B2), i.e. ``alpha0 = ||omega0|| / rho0 < 1``. Then
``r`` is driven into the ball ``|r_i| <= gamma0`` of Eq. (42) and, while outside it,

    ||r(t)|| <= exp(-eta t) sqrt(2 V0(t0) / lambda_min(M)),   eta = lambda_min(K_D0) / lambda_max(M)

(Eqs. 43-45). Two remarks on the printed Eq. (45): it omits the factor 2 that
``V0 = r^T M r / 2`` (Eq. 39) gives (at ``t = t0`` the printed bound is below
``||r(t0)||`` for ``M`` close to a multiple of the identity), and it holds only while Eq.
(41) does, so a run that starts on the trajectory (``r(t0) = 0``) leaves it at once. What
holds at every sample is the comparison bound that keeps the ball's term of Eq. (40):
with ``x (alpha0 - tanh(s x)) <= alpha0 gamma0`` for ``0 <= x < gamma0``,

    dV0/dt <= -2 eta V0 + n ||omega0|| gamma0,    so   ||r(t)|| <= sqrt(2 W(t) / lambda_min(M)),
    dW/dt = -2 eta W + n ||omega0|| gamma0,   W(t0) = V0(t0),

which reduces to the corrected Eq. (45) when ``omega0 = 0``. ``W`` is integrated exactly
between samples with the larger end value of the forcing held over the interval (the
recorded samples are all we have; at the case's 1 ms output rate the forcing changes
little over one sample). ``lambda_min(M)``, ``lambda_max(M)`` are the extremes of the
plant's inertia over the run's samples.

``omega0`` is evaluated from (B3) with the plant's dynamics terms and the recorded
friction torque; :func:`omega0` reuses the controller's own feedforward (Eq. 36), so
``Mhat vdot + Chat v + Ghat`` is the torque the controller applied.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..reference import Reference, RefSample
from ..robot import Robot, Terms
from .tracking import CaiSongTracking

if TYPE_CHECKING:  # a type only: controllers never import the results back
    from ..results import Trajectory


def omega0(controller: CaiSongTracking, terms: Terms, ref: RefSample,
           tau_friction: np.ndarray) -> np.ndarray:
    """The uncertainty of Eq. (B3) at one state [N·m], shape (nv,).

    ``omega0 = (Mhat - M) vdot + (Chat - C) v + (Ghat - G) + Gamma_fric``, with the
    paper's ``v, vdot`` (the reference velocity and acceleration of Eqs. 31-32).

    Args:
        controller: the bound tracking controller (its nominal model and gravity).
        terms: the *plant's* dynamics terms at ``(q, qdot)``.
        ref: the desired motion at that instant.
        tau_friction: the friction torque acting on the joints [N·m], shape (nv,).
    """
    s = controller.sliding(terms.q, terms.v, ref)
    plant = terms.M @ s.a_r + terms.C @ s.v_r + terms.G
    return controller.feedforward(terms, s) - plant + tau_friction


@dataclass(frozen=True)
class Theorem2Trace:
    """Theorem 2's quantities at each recorded sample (arrays of shape (N,)).

    Attributes:
        t: sample times [s].
        r_norm: ``||r(t)||`` [rad/s] (Eq. 33).
        omega0_norm: ``||omega0(t)||`` [N·m] (B3).
        rho0: the controller's bound of Eq. (B1) [N·m].
        alpha0: ``||omega0|| / rho0`` (below Eq. 40); B2 asks for ``< 1``.
        margin: ``rho0 - ||omega0||`` [N·m]; B2 asks for ``> 0``.
        gamma0: radius of Eq. (42) [rad/s]; ``inf`` where ``alpha0 >= 1``.
        bound_eq45: the corrected Eq. (45), ``exp(-eta (t - t0)) sqrt(2 V0(t0)/lambda_min(M))``.
        bound: the comparison bound on ``||r||`` that keeps the ball term [rad/s]; ``inf``
            (void) from the first sample where B2 fails.
        eta: the rate ``lambda_min(K_D0) / lambda_max(M)`` [1/s] (Eq. 44).
        lambda_min_M, lambda_max_M: extremes of the plant's inertia eigenvalues over the
            run [kg·m^2].
    """

    t: np.ndarray
    r_norm: np.ndarray
    omega0_norm: np.ndarray
    rho0: np.ndarray
    alpha0: np.ndarray
    margin: np.ndarray
    gamma0: np.ndarray
    bound_eq45: np.ndarray
    bound: np.ndarray
    eta: float
    lambda_min_M: float
    lambda_max_M: float

    def summary(self) -> dict[str, Any]:
        """JSON-ready: whether B2 and the bound held over the whole run, and the worst case."""
        worst = int(np.argmin(self.margin))
        finite = np.isfinite(self.bound)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(self.bound > 0, self.r_norm / self.bound,
                             np.where(self.r_norm > 0, np.inf, 0.0))
        outside = self.r_norm > self.bound_eq45
        return {
            "eta": self.eta,
            "lambda_min_M": self.lambda_min_M,
            "lambda_max_M": self.lambda_max_M,
            "b2_held": bool(np.all(self.alpha0 < 1.0)),
            "max_alpha0": float(self.alpha0.max()),
            "worst_margin": float(self.margin[worst]),
            "worst_margin_t": float(self.t[worst]),
            "max_gamma0": float(self.gamma0.max()),
            "final_gamma0": float(self.gamma0[-1]),
            # void (inf) from the first sample where B2 fails: then it did not hold
            "bound_held": bool(np.all(finite) and np.all(self.r_norm <= self.bound)),
            "bound_void_from_t": None if finite.all() else float(self.t[np.argmin(finite)]),
            "max_r_over_bound": float(ratio.max()),
            "eq45_held": bool(not outside.any()),
            "eq45_first_exceeded_t": float(self.t[np.argmax(outside)]) if outside.any()
            else None,
            "max_r_norm": float(self.r_norm.max()),
            "final_r_norm": float(self.r_norm[-1]),
        }


def theorem2_trace(traj: Trajectory, controller: CaiSongTracking, robot: Robot,
                   reference: Reference) -> Theorem2Trace:
    """Theorem 2's quantities along ``traj`` (see the module docstring).

    Args:
        traj: a run of ``controller`` on ``robot``.
        controller: the bound tracking controller (``cai_song_tracking`` or ``_practical``).
        robot: the plant.
        reference: the run's desired motion (its accelerations are not recorded).
    """
    n, nv = len(traj.t), traj.nv
    w0 = np.empty(n)
    rho0 = np.empty(n)
    r_norm = np.empty(n)
    eig = np.empty((n, nv))
    V0_start = 0.0
    for k in range(n):
        q, v = traj.q[k], traj.v[k]
        terms = robot.terms(q, v)
        ref = reference.sample(float(traj.t[k]))
        s = controller.sliding(q, v, ref)
        w0[k] = np.linalg.norm(omega0(controller, terms, ref, traj.tau_friction[k]))
        rho0[k] = float(controller.rho0(q, v, s))
        r_norm[k] = np.linalg.norm(s.r)
        eig[k] = np.linalg.eigvalsh(terms.M)
        if k == 0:
            V0_start = 0.5 * s.r @ terms.M @ s.r  # Eq. (39)
    lam_min, lam_max = float(eig[:, 0].min()), float(eig[:, -1].max())
    eta = float(np.min(controller.p.kd) / lam_max)  # Eq. (44)
    alpha0 = w0 / rho0
    held = alpha0 < 1.0
    gamma0 = np.full(n, np.inf)
    gamma0[held] = [float(controller.gamma0(float(t), a)) for t, a in
                    zip(traj.t[held], alpha0[held], strict=True)]  # Eq. (42)
    t = traj.t - traj.t[0]
    bound_eq45 = np.exp(-eta * t) * np.sqrt(2.0 * V0_start / lam_min)  # Eq. (45), corrected
    return Theorem2Trace(traj.t.copy(), r_norm, w0, rho0, alpha0, rho0 - w0, gamma0, bound_eq45,
                         _comparison_bound(t, V0_start, eta, nv * w0 * gamma0, lam_min),
                         eta, lam_min, lam_max)


def _comparison_bound(t: np.ndarray, V0: float, eta: float, forcing: np.ndarray,
                      lam_min: float) -> np.ndarray:
    """``sqrt(2 W / lambda_min)`` with ``dW/dt = -2 eta W + forcing``, ``W(t0) = V0``."""
    W = np.empty_like(t)
    W[0] = V0
    decay = np.exp(-2.0 * eta * np.diff(t))
    held = np.maximum(forcing[1:], forcing[:-1])
    for k in range(len(t) - 1):
        W[k + 1] = decay[k] * W[k] + held[k] * (1.0 - decay[k]) / (2.0 * eta)
    return np.sqrt(2.0 * W / lam_min)
