"""Cai & Song's time-invariant smooth regulator, Eqs. (6)-(9), Theorem 1.

Besides the controller this module holds its analysis: Theorem 1's error bound
(:func:`q_max`, Eq. 8), the Lyapunov function of the proof (Eq. 9,
:meth:`CaiSongRegulator.lyapunov`), and design helpers that invert Eq. (8) for a wanted
accuracy (:func:`alpha_for`, :func:`eps_for`, :func:`design_regulator`) and check that a
sampled (zero-order-hold) implementation can resolve the ``tanh`` band
(:func:`sampled_alpha_limit`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import ParameterError, SamplingWarning
from ..params import Param
from ..robot import Robot
from .controller import Controller


def q_max(tau_max: np.ndarray, eps: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Theorem 1's bound on the steady-state error of each joint [rad], Eq. (8):

        q_max = ln(1 + 2 tau_max / eps) / (2 alpha)
    """
    tau_max, eps, alpha = (np.asarray(x, dtype=float) for x in (tau_max, eps, alpha))
    return np.log1p(2.0 * tau_max / eps) / (2.0 * alpha)


def alpha_for(accuracy: Any, tau_max: Any, eps: Any) -> np.ndarray:
    """The ``alpha`` [1/rad] for which Eq. (8) gives ``q_max = accuracy`` at this ``eps``.

    Args:
        accuracy: wanted bound on each joint's final error [rad], > 0.
        tau_max: breakaway torque of each joint [N·m], >= 0.
        eps: margin of Eq. (7) [N·m], > 0.
    """
    accuracy, tau_max, eps = _positive(accuracy=accuracy, tau_max=tau_max, eps=eps)
    return np.log1p(2.0 * tau_max / eps) / (2.0 * accuracy)


def eps_for(accuracy: Any, tau_max: Any, alpha: Any) -> np.ndarray:
    """The ``eps`` [N·m] for which Eq. (8) gives ``q_max = accuracy`` at this ``alpha``.

    Eq. (8) solved for ``eps``: ``eps = 2 tau_max / (exp(2 alpha accuracy) - 1)``.
    """
    accuracy, tau_max, alpha = _positive(accuracy=accuracy, tau_max=tau_max, alpha=alpha)
    return 2.0 * tau_max / np.expm1(2.0 * alpha * accuracy)


def sampled_alpha_limit(kp: Any, kv: Any, tau_ms: Any, dt: float) -> np.ndarray:
    """Largest ``alpha`` [1/rad] a controller sampled every ``dt`` seconds can resolve.

    Near its target the regulator is a spring of stiffness ``k = kp + tau_ms alpha``
    (the slope of Eq. 7 at ``e = 0``) and a damper ``kv``. For one joint of inertia
    ``m`` driven by that law through a zero-order hold of period ``dt``, the sampled
    loop ``x_{k+1} = (Phi - Gamma K) x_k`` has characteristic polynomial
    ``z^2 - (2 - c - a/2) z + (1 - c + a/2)`` with ``a = k dt^2 / m``,
    ``c = kv dt / m``; Jury's test gives stability iff ``kv dt < 2 m`` and

        k dt < 2 kv,   i.e.   alpha < (2 kv / dt - kp) / tau_ms,

    independent of the inertia. Above this limit the band ``|e| < 1/alpha`` where
    ``tanh`` is not saturated is narrower than one sample can resolve: without friction
    the sampled controller limit-cycles around the target instead of settling inside
    ``q_max``. Friction and coupling are neglected in this estimate; stiction can still
    catch the joint inside the bound (a joint at rest stays at rest only there).

    Returns:
        the limit per joint [1/rad]; 0 where even the PD part is unstable (``kp dt >= 2 kv``).
    """
    if not np.isfinite(dt) or dt <= 0:
        raise ParameterError(f"sampled_alpha_limit: 'dt' must be a positive number, got {dt!r}")
    kp, kv, tau_ms = (np.asarray(x, dtype=float) for x in (kp, kv, tau_ms))
    return np.maximum(2.0 * kv / dt - kp, 0.0) / tau_ms


def design_regulator(accuracy: Any, tau_max: Any, kp: Any, kv: Any, *, eps: Any = None,
                     alpha: Any = None, dt: float | None = None) -> dict[str, np.ndarray]:
    """Parameters of :class:`CaiSongRegulator` whose Eq. (8) bound is ``accuracy``.

    Give exactly one of ``eps`` (then ``alpha`` is chosen) or ``alpha`` (then ``eps``).
    With ``dt``, warn (:class:`~stickslip.exceptions.SamplingWarning`) if a controller
    sampled at that period cannot resolve the resulting band
    (:func:`sampled_alpha_limit`).

    Args:
        accuracy: wanted bound on each joint's final error [rad], scalar or (nv,).
        tau_max: breakaway torque of each joint [N·m].
        kp, kv: gains [N·m/rad], [N·m·s/rad].
        eps: margin [N·m]; or
        alpha: tanh sharpness [1/rad].
        dt: control period of a sampled implementation [s], optional.

    Returns:
        ``dict(kp=, kv=, eps=, alpha=, tau_max=)``, ready for ``CaiSongRegulator(**d)``.
    """
    if (eps is None) == (alpha is None):
        raise ParameterError("design_regulator: give exactly one of 'eps' or 'alpha'")
    if alpha is None:
        alpha = alpha_for(accuracy, tau_max, eps)
    else:
        eps = eps_for(accuracy, tau_max, alpha)
    kp, kv, tau_max, eps, alpha = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (kp, kv, tau_max, eps, alpha)))
    params = dict(kp=kp.copy(), kv=kv.copy(), eps=eps.copy(), alpha=alpha.copy(),
                  tau_max=tau_max.copy())
    if dt is not None:
        message = _unresolved_message(params["alpha"], kp, kv, tau_max + eps, dt)
        if message:
            warnings.warn(message, SamplingWarning, stacklevel=2)
    return params


class CaiSongRegulator(Controller):
    """Smooth robust regulator, Eqs. (6)-(7):

        tau = G(q) - kv v - kp e - tau_ms tanh(alpha e),   tau_ms = tau_max + eps,

    with ``e = q - q_d`` (the paper puts the target at the origin). ``tau_max`` is the
    controller's knowledge of each joint's breakaway torque, which may differ from the
    plant's. With exact ``tau_max`` and ``G``, Theorem 1 bounds the final error by
    :func:`q_max` (Eq. 8), and the Lyapunov function of Eq. (9)
    (:meth:`lyapunov`) does not rise along the closed loop.
    """

    name = "cai_song_regulator"
    uses_gravity = True
    stiffness, damping = "kp", "kv"
    batches = True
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

    @staticmethod
    def law(q, v, q_ref, v_ref, kp, kv, eps, alpha, tau_max):  # type: ignore[no-untyped-def]
        e = q - q_ref
        gamma_non = (tau_max + eps) * np.tanh(alpha * e)  # Eq. (7)
        return -kv * v - kp * e - gamma_non  # Eq. (6) less G(q), which compute adds

    def tanh_band(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        return self.p.alpha, self.tau_ms, self.q_max()

    # ------------------------------------------------------------- analysis
    def lyapunov(self, robot: Robot, q: np.ndarray, v: np.ndarray,
                 q_ref: np.ndarray | Sequence[float] | float = 0.0) -> np.ndarray:
        """Theorem 1's Lyapunov function, Eq. (9), at each sample [J]:

            V = 1/2 v^T M(q) v + 1/2 e^T Kp e + sum_i (tau_ms_i / alpha_i) ln cosh(alpha_i e_i)

        with ``e = q - q_ref`` and ``M`` the *plant's* inertia (Pinocchio's CRBA): the
        function of the proof, not of the controller's model. Along the closed loop with
        exact gravity and dissipative friction ``dV/dt = -v^T Kv v - sum |v_i| tau_slip_i``
        (Eq. 12), so it never rises. Meant for a set-point (``v_ref = 0``).

        Args:
            robot: the plant.
            q, v: joint positions and velocities, shape (nv,) or (N, nv).
            q_ref: the set-point, shape (nv,) or (N, nv).

        Returns:
            V, shape () or (N,).
        """
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        e = q - np.asarray(q_ref, dtype=float)
        qs, vs = np.atleast_2d(q), np.atleast_2d(v)
        kinetic = np.array([0.5 * vi @ robot.M(qi) @ vi for qi, vi in zip(qs, vs, strict=True)])
        kinetic = kinetic.reshape(q.shape[:-1])
        alpha = self.p.alpha
        potential = 0.5 * np.sum(self.p.kp * e * e, axis=-1)
        nonlinear = np.sum(self.tau_ms / alpha * _log_cosh(alpha * e), axis=-1)
        return kinetic + potential + nonlinear

    def sampling_message(self, dt: float) -> str | None:
        """Why control sampled every ``dt`` [s] cannot resolve this controller's ``tanh``
        band (:func:`sampled_alpha_limit`), or None if it can. The simulation's guards
        issue it as a :class:`SamplingWarning` for sampled runs."""
        return _unresolved_message(self.p.alpha, self.p.kp, self.p.kv, self.tau_ms, dt)

    def check_sampling(self, dt: float) -> None:
        """Warn (:class:`SamplingWarning`) with :meth:`sampling_message`, if any."""
        message = self.sampling_message(dt)
        if message:
            warnings.warn(message, SamplingWarning, stacklevel=2)


def _log_cosh(x: np.ndarray) -> np.ndarray:
    """``ln cosh x`` without overflow (``alpha e`` reaches 1e8 with the paper's alpha)."""
    ax = np.abs(x)
    return ax + np.log1p(np.exp(-2.0 * ax)) - np.log(2.0)


def _positive(**values: Any) -> list[np.ndarray]:
    out = []
    for name, value in values.items():
        arr = np.asarray(value, dtype=float)
        bad = ~np.isfinite(arr) | (arr < 0 if name == "tau_max" else arr <= 0)
        if bad.any():
            rel = ">= 0" if name == "tau_max" else "> 0"
            raise ParameterError(f"regulator design: '{name}' must be finite and {rel}, "
                                 f"got {arr.tolist()}")
        out.append(arr)
    return out


def _unresolved_message(alpha, kp, kv, tau_ms, dt: float) -> str | None:
    limit = sampled_alpha_limit(kp, kv, tau_ms, dt)
    alpha = np.broadcast_to(np.asarray(alpha, dtype=float), np.broadcast(alpha, limit).shape)
    bad = alpha > limit
    if not bad.any():
        return None
    idx = np.flatnonzero(bad.reshape(-1))
    flat_a, flat_l = alpha.reshape(-1), np.broadcast_to(limit, alpha.shape).reshape(-1)
    joints = ", ".join(f"joint {i}: alpha = {flat_a[i]:.3g} > {flat_l[i]:.3g}" for i in idx)
    return (f"cai_song_regulator: the tanh band 1/alpha is narrower than a controller "
            f"sampled every dt = {dt:g} s can resolve (limit (2 kv/dt - kp)/tau_ms; {joints}): "
            "the sampled loop is unstable near the target and, unless stiction holds the "
            "joint, limit-cycles there instead of settling inside q_max. Lower alpha, raise "
            "eps, or sample faster (or simulate an analog controller: method = 'event' "
            "without control_dt).")
