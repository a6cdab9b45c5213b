"""The exact invariant set of Theorem 1, Eqs. (17)-(18), beside Eq. (8)'s bound.

At rest under the regulator of Eq. (6) a joint is held by stiction as long as

    K_p,i |q_i| + tau_ms,i tanh(alpha_i |q_i|) <= tau_max,i                      (18)

(Eq. 17 with both terms of the sign of ``q_i``). The left side increases with
``|q_i|``, so the set is the interval ``|q_i| <= rho_i`` whose radius ``rho_i`` solves
Eq. (18) with equality. The paper drops ``K_p |q_i|`` (Eq. 19) to get the closed form of
Eqs. (20)-(21) = Eq. (8), ``q_max``, which is therefore an upper bound: ``rho_i <= q_max_i``,
with equality only for ``K_p = 0``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import brentq

from .regulator import q_max


def invariant_radius(kp: Any, tau_max: Any, eps: Any, alpha: Any) -> np.ndarray:
    """Radius of the largest invariant set, the root of Eq. (18) per joint [rad].

    Args:
        kp: proportional gain [N·m/rad], > 0, scalar or (nv,).
        tau_max: breakaway torque [N·m], >= 0 (the plant's, known exactly in Theorem 1).
        eps: margin of Eq. (7) [N·m], > 0 (``tau_ms = tau_max + eps``).
        alpha: tanh sharpness [1/rad], > 0.

    Returns:
        ``rho``, broadcast shape of the inputs; ``0 <= rho <= q_max`` (Eq. 8).
    """
    kp, tau_max, eps, alpha = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (kp, tau_max, eps, alpha)))
    upper = q_max(tau_max, eps, alpha)
    out = np.zeros(kp.shape)
    for i in np.ndindex(kp.shape):
        k, tm, ms, a = kp[i], tau_max[i], tau_max[i] + eps[i], alpha[i]
        if tm == 0.0:
            continue
        # in y = alpha |q| the equation is O(1) even for the paper's alpha = 1e8
        f = lambda y, k=k, tm=tm, ms=ms, a=a: k * y / a + ms * np.tanh(y) - tm  # noqa: E731
        y = brentq(f, 0.0, a * upper[i], xtol=1e-15, rtol=4 * np.finfo(float).eps)
        out[i] = y / a
    return out
