"""How a run met the arm's limits: time beyond the robot file's position, velocity and
effort limits, time saturated at the actuators' effort limits, time at hard stops, and
the one-line messages about them. Pure functions of a
:class:`~stickslip.results.trajectory.Trajectory`, JSON-ready, for ``summary.json``.

Each time is the summed sample interval of the recorded samples concerned (left rule:
sample ``k`` stands for ``[t_k, t_{k+1})``), so it is resolved at the run's ``output_dt``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .trajectory import Trajectory


def limit_violations(traj: Trajectory, limits: Any) -> dict[str, dict[str, float]]:
    """Per joint, how long the run spent beyond the robot file's limits [s].

    ``outside_position_s``: ``q`` outside ``[lower, upper]``; ``above_velocity_s``:
    ``|v| > velocity``; ``above_effort_s``: ``|tau| > effort`` (the controller's torque).
    Each is the summed sample interval of the recorded samples in violation (left
    rule, at ``output_dt``), with the peak ``|v|`` and ``|tau|`` seen. Joints without a
    limit never violate it; the run itself saturates only with ``effort_limits``
    (:func:`saturation`) and stops at the position limits only with ``position_limits =
    "stop"`` (:func:`time_at_stops`).

    Args:
        traj: the run.
        limits: a :class:`~stickslip.robot.limits.JointLimits` (``robot.limits``).
    """
    with np.errstate(invalid="ignore"):  # tau is NaN when torques were not recorded
        outside = _seconds(traj, (traj.q < limits.lower) | (traj.q > limits.upper))
        fast = _seconds(traj, np.abs(traj.v) > limits.velocity)
        strong = _seconds(traj, np.abs(traj.tau) > limits.effort)
    peak_v, peak_tau = np.abs(traj.v).max(axis=0), np.nanmax(np.abs(traj.tau), axis=0,
                                                            initial=0.0)
    return {name: {"outside_position_s": float(outside[i]), "above_velocity_s": float(fast[i]),
                   "above_effort_s": float(strong[i]), "max_abs_v": float(peak_v[i]),
                   "max_abs_tau": float(peak_tau[i])}
            for i, name in enumerate(traj.joint_names)}


def _seconds(traj: Trajectory, mask: np.ndarray) -> np.ndarray:
    """Per joint, the summed sample intervals of the samples where ``mask`` (N, nv) holds
    (left rule: sample ``k`` stands for ``[t_k, t_{k+1})``) [s], shape (nv,)."""
    dt = np.diff(traj.t)
    return (mask[:-1] * dt[:, None]).sum(axis=0) if len(dt) else np.zeros(mask.shape[1])


def saturation(traj: Trajectory) -> dict[str, dict[str, float | None]] | None:
    """Per joint, how long the applied torque sat at the actuators' effort limit.

    ``effort_limit`` [N·m or N] (None: the joint has none), ``saturated_s``: the time
    with ``|tau| >= effort_limit`` on the recorded samples (left rule, resolved at the
    recording interval ``output_dt``; the saturated torque is exactly the limit), and
    ``fraction`` of the run's duration. None if the run applied no effort limits
    (``traj.stats["effort_limit"]``, :meth:`~stickslip.simulation.ClosedLoop.limit_stats`).
    """
    given = traj.stats.get("effort_limit")
    if not given:
        return None
    limit = np.array([np.inf if given.get(j) is None else given[j] for j in traj.joint_names])
    with np.errstate(invalid="ignore"):  # tau is NaN when torques were not recorded
        at_limit = _seconds(traj, np.abs(traj.tau) >= limit)
    duration = float(traj.t[-1] - traj.t[0]) if len(traj.t) else 0.0
    return {name: {"effort_limit": given.get(name), "saturated_s": float(at_limit[i]),
                   "fraction": float(at_limit[i] / duration) if duration > 0 else 0.0}
            for i, name in enumerate(traj.joint_names)}


def saturation_message(report: dict[str, dict[str, float | None]] | None,
                       robot_name: str) -> str | None:
    """One line naming the joints whose actuators saturated, or None if none did."""
    parts = [f"{name} for {row['saturated_s']:.3g} s ({100 * row['fraction']:.3g} % of the "
             "run)" for name, row in (report or {}).items() if row["saturated_s"] > 0]
    if not parts:
        return None
    return (f"{robot_name}: the actuators saturated at their effort limits: "
            + "; ".join(parts) + " (Cai & Song's bounds assume they do not)")


def time_at_stops(traj: Trajectory, limits: Any) -> dict[str, float]:
    """Per joint, how long the run spent at one of its hard stops [s] (``q`` at a
    position limit, :meth:`~stickslip.robot.limits.JointLimits.at_stop`; the summed
    sample interval of the recorded samples there, left rule, as
    :func:`limit_violations`)."""
    seconds = _seconds(traj, limits.at_stop(traj.q))
    return {name: float(seconds[i]) for i, name in enumerate(traj.joint_names)}


def limit_message(report: dict[str, dict[str, float]], robot_name: str) -> str | None:
    """One line naming the joints and times beyond their limits, or None if there are none."""
    kinds = (("outside_position_s", "outside its position range"),
             ("above_velocity_s", "above its velocity limit"),
             ("above_effort_s", "above its effort limit"))
    parts = [f"{name} {words} for {row[key]:.3g} s" for name, row in report.items()
             for key, words in kinds if row[key] > 0]
    if not parts:
        return None
    return (f"{robot_name}: the run went beyond the robot file's limits (not enforced): "
            + "; ".join(parts))
