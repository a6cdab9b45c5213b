"""Per-joint fits of the toolkit's static friction models to a residual torque.

The residual ``r = tau - (rigid-body torque)`` of a slipping joint is the torque that
overcomes friction, plus a sensor offset ``c`` fitted as a nuisance term:

    r = -slip_torque(q, v) + c = sgn(v) tau_slip(q, v) + c        (Eq. 1, slip part)

Each model is evaluated through its own class (``stickslip.friction``), so the law
fitted is the law simulated. Samples slower than ``v_min`` are left out: there the
joint may stick and ``r`` is a holding torque, not friction (``tau_max`` comes from
them instead, :mod:`.breakaway_estimate`). LuGre is not fitted (its bristle parameters
need its state simulated along the log); the report says so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from ..exceptions import ParameterError
from ..friction import FRICTION_MODELS, Friction

STATIC_MODELS = ("coulomb", "coulomb_viscous", "exponential", "exponential_viscous",
                 "stribeck", "gaz_panda", "position_dependent", "cai_song_case2")
NOT_FITTED = {"lugre": "dynamic (bristle) parameters need the state simulated along the log; "
                       "not fitted by this version"}
BASELINE = "coulomb_viscous"
MAX_NFEV = 60  # residual evaluations per start of a nonlinear fit


@dataclass(frozen=True)
class _Spec:
    """How one model is fitted: ``x`` (bounded vector, offset last) -> class parameters."""

    decode: Callable[[np.ndarray, float], dict]
    starts: Callable[[np.ndarray, np.ndarray, np.ndarray], list[np.ndarray]]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    identifiability: str
    speeds: tuple[int, ...] = ()  # entries of x that are log-speeds, kept within the data
    inverse_speeds: tuple[int, ...] = ()  # entries that are log(1 / speed)


@dataclass
class JointFit:
    """One model fitted to one joint.

    Attributes:
        model: the model's name (a key of ``FRICTION_MODELS``).
        params: the class's parameters [SI], scalars.
        offset: the fitted torque offset [N·m].
        fit_rms: RMS of the residual on the fit samples [N·m].
        cond: condition number of the fit's Jacobian, columns scaled to unit norm.
        identifiability: what the data can and cannot pin down for this model.
    """

    model: str
    params: dict
    offset: float
    fit_rms: float
    cond: float
    identifiability: str
    holdout_rms: float | None = None
    extra: dict = field(default_factory=dict)

    def friction(self) -> Friction:
        return FRICTION_MODELS[self.model](**self.params)

    def predict(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Predicted residual torque ``-slip_torque + offset`` [N·m], shape of ``v``."""
        return -self.friction().slip_torque(q, v) + self.offset


def _vscale(v: np.ndarray) -> float:
    return float(np.percentile(np.abs(v), 90)) or 1.0


def _level(v: np.ndarray, r: np.ndarray) -> float:
    return float(np.median(np.abs(r - np.median(r)))) or 1e-3


def _speeds(v):
    return [0.03 * _vscale(v), 0.2 * _vscale(v)]


SPECS: dict[str, _Spec] = {
    "coulomb": _Spec(lambda x, tm: dict(a=x[0], tau_max=max(tm, x[0])),
                     lambda q, v, r: [np.array([_level(v, r), 0.0])],
                     (0.0, -np.inf), (np.inf, np.inf), "a and the offset: linear, always"),
    "coulomb_viscous": _Spec(
        lambda x, tm: dict(a=x[0], b=x[1], tau_max=max(tm, x[0])),
        lambda q, v, r: [np.array([_level(v, r), 0.0, 0.0])],
        (0.0, 0.0, -np.inf), (np.inf, np.inf, np.inf),
        "a, b and the offset: linear, identifiable whenever v changes sign and speed"),
    "exponential": _Spec(
        lambda x, tm: dict(tau_max=x[0], tau_a=x[1] * x[0], qdot0=np.exp(x[2])),
        lambda q, v, r: [np.array([_level(v, r), 0.3, np.log(s), 0.0]) for s in _speeds(v)],
        (0.0, 0.0, -12.0, -np.inf), (np.inf, 1.0, 6.0, np.inf),
        "tau_max (slip at v -> 0) and qdot0 only if the log has slow slipping; the level at "
        "speed, tau_max - tau_a, always", speeds=(2,)),
    "exponential_viscous": _Spec(
        lambda x, tm: dict(tau_max=x[0], tau_a=x[1] * x[0], qdot0=np.exp(x[2]), k_v=x[3]),
        lambda q, v, r: [np.array([_level(v, r), 0.3, np.log(s), 0.0, 0.0])
                         for s in _speeds(v)],
        (0.0, 0.0, -12.0, 0.0, -np.inf), (np.inf, 1.0, 6.0, np.inf, np.inf),
        "as exponential; k_v trades off against tau_a when qdot0 is large", speeds=(2,)),
    "stribeck": _Spec(
        lambda x, tm: dict(a=x[0], tau_max=x[0] + x[1], qdot_s=np.exp(x[2]), delta=x[3],
                           b=x[4]),
        lambda q, v, r: [np.array([_level(v, r), 0.3 * _level(v, r), np.log(s), 2.0, 0.0, 0.0])
                         for s in _speeds(v)],
        (0.0, 0.0, -12.0, 0.5, 0.0, -np.inf), (np.inf, np.inf, 6.0, 4.0, np.inf, np.inf),
        "a and b always; tau_max and qdot_s only from slow slipping (about 10 % with a few "
        "hundred samples below qdot_s); delta is weakly identifiable (tens of %)", speeds=(2,)),
    "gaz_panda": _Spec(
        lambda x, tm: dict(phi1=x[0], phi2=np.exp(x[1]), phi3=x[2]),
        lambda q, v, r: [np.array([2.0 * _level(v, r), np.log(3.0 / s), 0.0, 0.0])
                         for s in _speeds(v)],
        (0.0, -6.0, -1.0, -np.inf), (np.inf, 9.0, 1.0, np.inf),
        "phi1 and phi2 well; phi3 trades off against the offset (both shift the curve)",
        inverse_speeds=(1,)),
    "position_dependent": _Spec(
        lambda x, tm: dict(a=x[0], b=x[1] * x[0], c=x[2], theta=x[3]),
        lambda q, v, r: _ripple_starts(q, v, r),
        (0.0, 0.0, 0.0, -np.pi, -np.inf), (np.inf, 1.0, 200.0, np.pi, np.inf),
        "a always; b, c, theta only if q covers at least one ripple period"),
    "cai_song_case2": _Spec(
        lambda x, tm: dict(tau_m0=tm, a0=0.0, b0=1.0, tau_b=x[0], tau_a=x[1],
                           qdot0=np.exp(x[2]), k_v=x[3], a=x[4] * x[0], b=x[5], theta=x[6]),
        lambda q, v, r: [np.r_[_level(v, r), 0.0, np.log(s), 0.0, x[1], x[2], x[3], x[4]]
                         for x in _ripple_starts(q, v, r)[:1] for s in _speeds(v)[:1]],
        (0.0, 0.0, -12.0, 0.0, 0.0, 0.0, -np.pi, -np.inf),
        (np.inf, np.inf, 6.0, np.inf, 1.0, 200.0, np.pi, np.inf),
        "slip part as exponential_viscous plus position_dependent; the breakaway ripple "
        "(a0, b0, theta0 of Eq. 47) needs rests at many positions: set a0 = 0, tau_m0 = "
        "the breakaway estimate", speeds=(2,)),
}


def fit_model(model: str, q: np.ndarray, v: np.ndarray, r: np.ndarray,
              tau_max: float = 0.0, v_floor: float | None = None) -> JointFit:
    """Fit ``model`` to one joint's slipping samples.

    Args:
        model: a key of ``SPECS``.
        q, v, r: positions, velocities and residual torque of the slipping samples, (N,).
        tau_max: the breakaway estimate [N·m], for models whose stiction is not part of
            their slip law (coulomb, coulomb_viscous, cai_song_case2).
        v_floor: the slowest speed fitted [rad/s] (default: the data's); velocity scales
            are kept between it and ten times the fastest speed, where data can see them.
    """
    spec = SPECS[model]
    cls = FRICTION_MODELS[model]
    scale = np.std(r) or 1.0

    def residual(x: np.ndarray) -> np.ndarray:
        try:
            friction = cls(**spec.decode(x, tau_max))
        except ParameterError:
            return np.full(r.shape, 1e3 * scale)
        return -friction.slip_torque(q, v) + x[-1] - r

    best = None
    lo, hi = np.array(spec.lower), np.array(spec.upper)
    slow = np.log(v_floor or max(float(np.min(np.abs(v))), 1e-9))
    fast = np.log(10.0 * float(np.max(np.abs(v))))
    lo[list(spec.speeds)], hi[list(spec.speeds)] = slow, fast
    lo[list(spec.inverse_speeds)], hi[list(spec.inverse_speeds)] = -fast, -slow
    pad_lo = np.where(np.isfinite(lo), 1e-9 * (np.abs(np.nan_to_num(lo)) + 1), 0.0)
    pad_hi = np.where(np.isfinite(hi), 1e-9 * (np.abs(np.nan_to_num(hi)) + 1), 0.0)
    inner_lo, inner_hi = lo + pad_lo, hi - pad_hi
    for x0 in spec.starts(q, v, r):
        x0 = np.clip(x0, inner_lo, inner_hi)
        sol = least_squares(residual, x0, bounds=(lo, hi), x_scale="jac", max_nfev=MAX_NFEV)
        if best is None or sol.cost < best.cost:
            best = sol
    jac = best.jac / np.maximum(np.linalg.norm(best.jac, axis=0), 1e-300)
    params = {k: float(val) for k, val in spec.decode(best.x, tau_max).items()}
    return JointFit(model, params, float(best.x[-1]), float(np.sqrt(np.mean(best.fun**2))),
                    float(np.linalg.cond(jac)), spec.identifiability)


def _ripple_starts(q: np.ndarray, v: np.ndarray, r: np.ndarray) -> list[np.ndarray]:
    """Start for ``a + b sin(c q + theta)``: the best ``c`` of a grid, each solved linearly."""
    span = max(float(np.ptp(q)), 1e-6)
    s = np.sign(v)
    best = (np.inf, None)
    for c in np.geomspace(np.pi / span, min(200.0, 40 * np.pi / span), 60):
        A = np.column_stack([s, s * np.sin(c * q), s * np.cos(c * q), np.ones_like(q)])
        coef, *_ = np.linalg.lstsq(A, r, rcond=None)
        cost = float(np.sum((A @ coef - r) ** 2))
        if cost < best[0] and coef[0] > 0:
            amp = float(np.hypot(coef[1], coef[2]))
            theta = float(np.arctan2(coef[2], coef[1]))
            best = (cost, np.array([coef[0], min(amp / coef[0], 0.99), c, theta, coef[3]]))
    if best[1] is None:
        return [np.array([_level(v, r), 0.1, np.pi / span, 0.0, 0.0])]
    return [best[1]]
