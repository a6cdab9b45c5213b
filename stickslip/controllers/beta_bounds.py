"""The coefficients of Eq. (B1) derived from bounds on the model error, Eqs. (B4)-(B6).

The tracking controller's bound ``rho0`` (Eq. B1) needs, for the nominal model
``Mhat, Chat, Ghat`` against any plant the uncertainty allows (Eqs. 26-28),

    beta1 = k1 ||Mtilde(q)||,   beta2 ||qdot|| = k2 ||Ctilde(q, qdot)||,   beta3 = k3 ||Gtilde(q)||
                                                                             (B4)-(B6)

with ``k_i > 1`` and ``||.||`` the spectral norm (Section 4.2). Case 2 takes constants
(the worst case over the workspace, as the paper says of its Table V). Here they are
computed for any URDF:

- the uncertainty is a set of plants: explicit ``true_models``, or a box of link masses
  (each body's inertia scaled with its mass, as ``Robot.with_joint_masses`` does). ``M``,
  ``C`` and ``G`` are linear in those masses and a norm is convex, so the worst plant of a
  box is one of its ``2^nv`` corners, which are enumerated;
- the workspace is sampled: ``n_samples`` configurations uniform in the joint limits
  (within ``[-pi, pi]``) from ``np.random.default_rng(seed)``, and at each ``n_directions``
  unit velocity directions (``C`` is linear in ``qdot``, so ``||Ctilde(q, qdot)|| / ||qdot||``
  depends on the direction only). A sampled maximum can only under-estimate the
  supremum; ``k_i > 1`` is the margin the paper asks for on top.

``xi1`` (Eq. B7) bounds the friction, which no model comparison gives: it stays the
user's (see :mod:`stickslip.controllers.sliding` for Case 2's reading).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ParameterError
from ..robot import Robot

MAX_CORNERS = 4096


@dataclass(frozen=True)
class BetaBounds:
    """Sampled suprema of the model-error norms and the ``beta`` they give.

    Attributes:
        sup_M: ``max ||Mhat - M||`` over the samples and plants [kg·m^2].
        sup_C: ``max ||Chat - C|| / ||qdot||`` [kg·m^2/rad].
        sup_G: ``max ||Ghat - G||`` [N·m].
        k: the margins ``(k1, k2, k3)``, each > 1.
        sampling: how the workspace and the uncertainty were covered.
    """

    sup_M: float
    sup_C: float
    sup_G: float
    k: tuple[float, float, float]
    sampling: dict[str, Any]

    @property
    def beta(self) -> tuple[float, float, float]:
        """``(beta1, beta2, beta3)`` of Eqs. (B4)-(B6)."""
        return (self.k[0] * self.sup_M, self.k[1] * self.sup_C, self.k[2] * self.sup_G)

    def summary(self) -> dict[str, Any]:
        """JSON-ready."""
        b = self.beta
        return {"beta1": b[0], "beta2": b[1], "beta3": b[2], "sup_M": self.sup_M,
                "sup_C": self.sup_C, "sup_G": self.sup_G, "k": list(self.k),
                "sampling": self.sampling}


def mass_box_models(robot: Robot, mass_ranges: Any) -> list[Robot]:
    """The corners of a box of link masses: ``robot`` with each combination of bounds.

    Args:
        robot: the kinematics (and centres of mass) the plants share.
        mass_ranges: ``[lo, hi]`` per joint [kg], shape (nv, 2); ``lo == hi`` for a known mass.
    """
    ranges = np.asarray(mass_ranges, dtype=float)
    if ranges.shape != (robot.nv, 2) or not np.all(np.isfinite(ranges)) or np.any(
            ranges[:, 0] > ranges[:, 1]) or np.any(ranges <= 0):
        raise ParameterError(f"beta bounds: 'mass_ranges' must be {robot.nv} pairs [lo, hi] of "
                             f"positive masses with lo <= hi, got {ranges.tolist()}")
    choices = [sorted(set(r.tolist())) for r in ranges]
    n = int(np.prod([len(c) for c in choices]))
    if n > MAX_CORNERS:
        raise ParameterError(f"beta bounds: {n} corners of the mass box exceed {MAX_CORNERS}; "
                             "fix some masses (lo = hi) or give true_models")
    return [robot.with_joint_masses(np.array(c)) for c in itertools.product(*choices)]


def beta_bounds(nominal: Robot, true_models: Sequence[Robot] | None = None, *,
                mass_ranges: Any = None, k: Any = (1.0, 1.0, 1.0), n_samples: int = 2000,
                n_directions: int = 16, seed: int = 0) -> BetaBounds:
    """``beta1-beta3`` of Eqs. (B4)-(B6) for ``nominal`` against the plants allowed.

    Args:
        nominal: the controller's model (``Mhat, Chat, Ghat``).
        true_models: the plants to bound against (e.g. the real arm); or
        mass_ranges: a box of link masses on ``nominal``'s kinematics, shape (nv, 2) [kg].
        k: the margins ``(k1, k2, k3)``; the paper asks ``> 1``; 1 gives the suprema.
        n_samples: sampled configurations.
        n_directions: sampled unit velocity directions per configuration (plus the axes).
        seed: seed of ``np.random.default_rng`` for both.
    """
    if (true_models is None) == (mass_ranges is None):
        raise ParameterError("beta bounds: give exactly one of 'true_models' or 'mass_ranges'")
    plants = list(true_models) if true_models is not None else mass_box_models(nominal,
                                                                               mass_ranges)
    if not plants or any(p.nv != nominal.nv for p in plants):
        raise ParameterError(f"beta bounds: every true model must have nv = {nominal.nv}")
    k = tuple(float(x) for x in np.broadcast_to(np.asarray(k, dtype=float), (3,)))
    if any(not np.isfinite(x) or x < 1.0 for x in k):
        raise ParameterError(f"beta bounds: the margins 'k' must be >= 1 (B4-B7), got {k}")
    from ..robot.limits import sample_configurations

    rng = np.random.default_rng(seed)
    qs = sample_configurations(nominal, n_samples, rng)
    dirs = rng.normal(size=(n_samples, n_directions, nominal.nv))
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    axes = np.eye(nominal.nv)
    sup = np.zeros(3)
    for q, us in zip(qs, dirs, strict=True):
        M_hat, G_hat = nominal.M(q), nominal.G(q)
        us = np.vstack([us, axes])
        C_hat = [nominal.C(q, u) for u in us]
        for plant in plants:
            sup[0] = max(sup[0], np.linalg.norm(M_hat - plant.M(q), 2))  # (B4)
            sup[1] = max(sup[1], max(np.linalg.norm(Ch - plant.C(q, u), 2)
                                     for Ch, u in zip(C_hat, us, strict=True)))  # (B5)
            sup[2] = max(sup[2], np.linalg.norm(G_hat - plant.G(q)))  # (B6)
    sampling = {"n_samples": n_samples, "n_directions": n_directions + nominal.nv,
                "seed": seed, "n_plants": len(plants),
                "configurations": "uniform in the joint limits within [-pi, pi]",
                "plants": "explicit models" if true_models is not None else
                "corners of the mass box"}
    margins: tuple[float, float, float] = (k[0], k[1], k[2])
    return BetaBounds(float(sup[0]), float(sup[1]), float(sup[2]), margins, sampling)
