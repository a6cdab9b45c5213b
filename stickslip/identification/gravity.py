"""Appendix A of Cai & Song (1994): estimate G(q) from breakaway torques, for any arm.

At rest, Eq. (4) reduces to ``G(q) = tau_appl - tau_stick``. ``G`` is linear in the
link masses and first moments, so with a regressor of known functions of ``q``

    G(q) = Phi(q) Psi                                                     (A1)

(the paper's two-link example, Eqs. A2-A3: ``Psi = [m12 l1 g, m2 l2 g]``,
``Phi = [[cos q1, cos(q1 + q2)], [0, cos(q1 + q2)]]``). :class:`GravityRegressor`
(:mod:`.regressor`) builds ``Phi`` for any URDF arm from Pinocchio's joint-torque regressor at
``v = a = 0`` (``pin.computeJointTorqueRegressor``; ``pin.computeStaticRegressor`` is
the centre-of-mass regressor, not the torque one), keeping each body's mass and
first moment and reducing them to an identifiable (base) set by column selection,
so that ``Phi`` has full column rank over configurations.

At the breakaway state joint ``i`` holds the largest static applied torque
``tau_ma,i = G_i + tau_max,i``, and with prior knowledge of ``tau_max``

    Psi = Phi(q)^-1 (Gamma_ma - Gamma_max)                                (A4)

:func:`estimate_gravity` chooses configurations where the stacked ``Phi`` is well
conditioned, measures ``Gamma_ma`` there in simulation
(:func:`~stickslip.identification.breakaway.measure_breakaway`) and solves Eq. (A4) by least
squares. Measuring the breakaway in both directions brackets ``G``,
``Gamma_ma+ - tau_max = G = Gamma_ma- + tau_max``, so their mean needs no prior
``tau_max`` at all (``directions = "both"``, the default of this generalised solve:
with an exact prior the two agree to the resolution, with a wrong prior ``"positive"``
carries the prior's error straight into ``G``); ``"positive"`` is the paper's Eq. (A4)
as printed, and the default of ``form = "planar"``: Eq. (A3)'s one-parameter-per-link
``Phi`` solved from a single configuration (:mod:`~stickslip.identification.planar`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import ParameterError
from ..friction.friction import Friction
from ..params import Param, check_joint_shape, resolve_params
from ..robot import Robot
from ..robot.limits import sample_configurations
from .breakaway import PROBE_FLOOR, PROBE_METHODS, measure_breakaway
from .regressor import GravityRegressor

DIRECTIONS = ("both", "positive", "negative")
# Largest counts accepted: each candidate is a regressor evaluation kept in memory
# (nv x r floats) and scanned once per chosen configuration; each configuration costs
# 2 nv bisections of simulated probes.
LIMITS = {"n_candidates": 100_000, "n_configs": 1_000}
FORMS = ("general", "planar")

SETTINGS = (
    Param("n_configs", default=None, kind="scalar", minimum=1.0,
          doc="static configurations measured; default 2 ceil(r / nv) + 1 (form 'general') "
              "or 1 (form 'planar', the paper's single configuration)"),
    Param("configurations", default=None, kind="any",
          doc="explicit configurations, shape (K, nv) [rad]; default: chosen for conditioning"),
    Param("resolution", default=1e-4, kind="scalar", strict=True,
          doc="width each breakaway torque is bisected to [N·m]"),
    Param("directions", default=None, kind="str",
          doc="'both' (mean of the two breakaways), 'positive' (Eq. A4) or 'negative'; "
              "default 'both' for form 'general', 'positive' (as printed) for 'planar'"),
    Param("form", default="general", kind="str",
          doc="'general' (any arm, first moments in 3-D) or 'planar' (Eq. A3 as printed)"),
    Param("on_link_line", default=None, kind="bool",
          doc="form 'planar': assert every centre of mass on its link line (default: "
              "checked on the model's inertials)"),
    Param("tau_max", default=None,
          doc="prior breakaway torques Gamma_max [N·m]; default the plant's tau_max(q)"),
    Param("method", default="timestep", kind="str",
          doc="simulator of the probes: 'timestep' or 'event'"),
    Param("probe_time", default=1e-3, kind="scalar", strict=True,
          doc="simulated time of each probe [s]"),
    Param("n_candidates", default=200, kind="scalar", minimum=1.0,
          doc="random configurations the well-conditioned ones are chosen from"),
    Param("seed", default=0, kind="scalar", doc="seed of the random configurations"),
)


@dataclass
class GravityEstimate:
    """An estimate of ``G(q) = Phi(q) Psi`` from measured breakaway torques.

    Assign it to ``controller.gravity_model`` to make a controller compensate it.

    Attributes:
        regressor: the ``Phi`` of Eq. (A1).
        psi: the estimated parameters [N·m or N], shape (r,).
        configurations: where the breakaway was measured [rad], shape (K, nv).
        lower, upper: measured smallest and largest static torques [N·m], (K, nv);
            ``upper`` is the paper's ``Gamma_ma``.
        tau_max_prior: the ``Gamma_max`` used in Eq. (A4) [N·m], (K, nv).
        directions: which breakaways entered the solve.
        resolution: the width each measured torque was bisected to [N·m]; each is
            within ``accuracy = resolution / 2 + PROBE_FLOOR`` of the truth.
        condition: condition number of the stacked, column-scaled regressor.
        stats: ``probes`` (simulations run) and ``wall_time_s``.
    """

    regressor: GravityRegressor
    psi: np.ndarray
    configurations: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tau_max_prior: np.ndarray
    directions: str
    resolution: float
    condition: float
    pinv: np.ndarray = field(repr=False)
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        """What each entry of ``psi`` is, in the robot's joint names (times ``|g|``)."""
        return self.regressor.names

    @property
    def tau_max_measured(self) -> np.ndarray:
        """Half the width of each static interval, the breakaway torque [N·m], (K, nv)."""
        return 0.5 * (self.upper - self.lower)

    def G(self, q: np.ndarray) -> np.ndarray:
        """The estimated gravity torques [N·m], shape of ``q`` ((nv,) or (B, nv))."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 2:
            return np.array([self.G(row) for row in q])
        return self.regressor.Phi(q) @ self.psi

    def error_bound(self, q: np.ndarray) -> np.ndarray:
        """Worst-case ``|G_est(q) - G(q)|`` [N·m], (nv,), from the measurement resolution.

        Every measured torque is within ``accuracy`` of the true breakaway (and the
        prior ``tau_max`` is taken as exact), so the error of Eq. (A4)'s least squares
        is at most ``accuracy * sum_j |(Phi(q) A^+)_ij|``.
        """
        accuracy = 0.5 * self.resolution + PROBE_FLOOR
        return accuracy * np.abs(self.regressor.Phi(q) @ self.pinv).sum(axis=1)

    def summary(self, robot: Robot, n_samples: int = 200) -> dict[str, Any]:
        """JSON-ready numbers (``summary.json``'s ``gravity_estimate``).

        ``max_error_bound`` is the largest :meth:`error_bound` over ``n_samples``
        random configurations of ``robot`` [N·m].
        """
        qs = sample_configurations(robot, n_samples, np.random.default_rng(0))
        return {
            "names": list(self.names), "psi": self.psi.tolist(),
            "configurations": self.configurations.tolist(), "directions": self.directions,
            "resolution": self.resolution, "condition": self.condition,
            "max_error_bound": float(max(self.error_bound(q).max() for q in qs)),
            **self.stats,
        }


def estimate_gravity(robot: Robot, friction: Friction, model: Robot | None = None,
                     **settings: Any) -> GravityEstimate:
    """Appendix A: measure breakaway torques on the plant and solve Eq. (A4) for ``Psi``.

    Args:
        robot: the plant, on which the breakaway is measured.
        friction: the plant's friction, bound to ``robot`` (its stiction is what holds).
        model: the robot whose kinematics define ``Phi`` (default ``robot``); its
            masses are not used.
        **settings: the keys of ``SETTINGS`` (scenario: ``[controller]
            gravity_estimation = {...}``): ``n_configs``, ``configurations``,
            ``resolution``, ``directions``, ``tau_max``, ``method``, ``probe_time``,
            ``n_candidates``, ``seed``.
    """
    s = gravity_settings(robot, settings)
    start = time.perf_counter()
    kinematics = model if model is not None else robot
    if s["form"] == "planar":
        from .planar import PlanarGravityRegressor

        regressor: GravityRegressor = PlanarGravityRegressor(kinematics, s["on_link_line"])
    else:
        regressor = GravityRegressor(kinematics)
    if regressor.nv != robot.nv:
        raise ParameterError(f"gravity estimation: the model has nv = {regressor.nv}, the "
                             f"plant nv = {robot.nv}")
    r, nv = regressor.n_parameters, robot.nv
    qs = s["configurations"]
    if qs is None:
        n_configs = s["n_configs"] or (math.ceil(r / nv) if s["form"] == "planar"
                                       else 2 * math.ceil(r / nv) + 1)
        rng = np.random.default_rng(s["seed"])
        qs = select_configurations(regressor, sample_configurations(
            robot, s["n_candidates"], rng), n_configs)
    if len(qs) * nv < r:
        raise ParameterError(f"gravity estimation: {len(qs)} configurations give "
                             f"{len(qs) * nv} equations for {r} parameters; use at least "
                             f"{math.ceil(r / nv)}")
    probes = [[measure_breakaway(robot, friction, q, i, resolution=s["resolution"],
                                 method=s["method"], probe_time=s["probe_time"])
               for i in range(nv)] for q in qs]
    lower = np.array([[b.lower for b in row] for row in probes])
    upper = np.array([[b.upper for b in row] for row in probes])
    prior = (np.array([friction.tau_max(q) for q in qs]) if s["tau_max"] is None
             else np.broadcast_to(s["tau_max"], lower.shape).copy())
    Phi = np.vstack([regressor.Phi(q) for q in qs])
    targets = {"positive": [upper - prior], "negative": [lower + prior],
               "both": [upper - prior, lower + prior]}[s["directions"]]
    A = np.vstack([Phi] * len(targets))
    b = np.concatenate([t.ravel() for t in targets])
    scale = np.linalg.norm(Phi, axis=0)
    pinv = np.linalg.pinv(A / scale) / scale[:, None]  # the solve of Eq. (A4), (r, rows)
    return GravityEstimate(
        regressor, pinv @ b, np.array(qs), lower, upper, prior, s["directions"],
        s["resolution"], float(np.linalg.cond(Phi / scale)), pinv,
        {"probes": sum(p.probes for row in probes for p in row),
         "wall_time_s": time.perf_counter() - start})


def select_configurations(regressor: GravityRegressor, candidates: np.ndarray,
                          n_configs: int) -> np.ndarray:
    """Greedy D-optimal choice: add the candidate that most raises ``log det(A'A)``.

    ``A`` stacks ``Phi`` at the chosen configurations, its columns scaled to unit RMS
    over the candidates, so the choice does not depend on units.
    """
    Phis = np.array([regressor.Phi(q) for q in candidates])  # (N, nv, r)
    Phis /= np.sqrt(np.mean(Phis ** 2, axis=(0, 1)))
    r = Phis.shape[2]
    info = 1e-9 * np.eye(r)
    chosen: list[int] = []
    for _ in range(min(n_configs, len(candidates))):
        gains = [-np.inf if k in chosen else np.linalg.slogdet(info + P.T @ P)[1]
                 for k, P in enumerate(Phis)]
        best = int(np.argmax(gains))
        chosen.append(best)
        info = info + Phis[best].T @ Phis[best]
    return candidates[chosen]


def gravity_settings(robot: Robot, values: dict) -> dict:
    """The estimation settings checked and completed with their defaults (raises
    :class:`~stickslip.exceptions.ParameterError` naming a bad one)."""
    owner = "gravity estimation"
    s = resolve_params(owner, SETTINGS, values)
    check_joint_shape(owner, s, SETTINGS, robot.nv, robot.joint_names)
    if s["directions"] is None:
        s["directions"] = "positive" if s["form"] == "planar" else "both"
    for key, choices in (("directions", DIRECTIONS), ("method", PROBE_METHODS),
                         ("form", FORMS)):
        if s[key] not in choices:
            raise ParameterError(f"{owner}: '{key}' must be one of {', '.join(choices)}, "
                                 f"got {s[key]!r}")
    for key in ("n_configs", "n_candidates", "seed"):
        if s[key] is not None:
            if float(s[key]) != int(s[key]):
                raise ParameterError(f"{owner}: '{key}' must be a whole number, got {s[key]}")
            s[key] = int(s[key])
    for key, limit in LIMITS.items():
        if s[key] is not None and s[key] > limit:
            raise ParameterError(f"{owner}: '{key}' = {s[key]} exceeds the limit {limit} "
                                 "(raise it in stickslip.identification.gravity.LIMITS "
                                 "from Python, or give "
                                 "the 'configurations' themselves)")
    for key in ("resolution", "probe_time"):
        s[key] = float(s[key])
    if s["configurations"] is not None:
        try:
            qs = np.array(s["configurations"], dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"{owner}: 'configurations' must be a list of joint "
                                 "vectors") from None
        if qs.ndim != 2 or qs.shape[1] != robot.nv or not np.all(np.isfinite(qs)):
            raise ParameterError(f"{owner}: 'configurations' must be finite, shape (K, "
                                 f"{robot.nv}); got shape {qs.shape}")
        s["configurations"] = qs
    return s


__all__ = ["GravityEstimate", "GravityRegressor", "estimate_gravity",
           "sample_configurations", "select_configurations"]
