"""Collects samples into a :class:`~stickslip.trajectory.Trajectory`; feeds observers.

An observer (a viewer, a progress bar) is any object with some of the methods of
:class:`Observer`; it sees each recorded sample as the loop produces it and never
takes part in a step.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from ..trajectory import ARRAYS, Event, Trajectory


class Observer(Protocol):
    """What the simulation loop calls on an observer (all optional)."""

    def on_start(self, robot: Any, options: Any) -> None: ...

    def on_sample(self, t: float, q: np.ndarray, v: np.ndarray, stuck: np.ndarray) -> None: ...

    def on_end(self, trajectory: Trajectory) -> None: ...


class Recorder:
    """Accumulates samples and events; notifies observers."""

    def __init__(self, joint_names: tuple[str, ...], observers: tuple = ()) -> None:
        self.joint_names = joint_names
        self.observers = tuple(o for o in observers if o is not None)
        self.rows: dict[str, list] = {k: [] for k in ARRAYS}
        self.events: list[Event] = []

    def start(self, robot: Any, options: Any) -> None:
        for o in self.observers:
            if hasattr(o, "on_start"):
                o.on_start(robot, options)

    def sample(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
               tau_friction: np.ndarray, stuck: np.ndarray, q_ref: np.ndarray,
               v_ref: np.ndarray) -> None:
        for key, value in (("t", t), ("q", q), ("v", v), ("tau", tau),
                           ("tau_friction", tau_friction), ("stuck", stuck), ("q_ref", q_ref),
                           ("v_ref", v_ref)):
            self.rows[key].append(np.array(value, copy=True))
        for o in self.observers:
            if hasattr(o, "on_sample"):
                o.on_sample(t, q, v, stuck)

    def event(self, t: float, joint: int, kind: str) -> None:
        self.events.append(Event(float(t), int(joint), kind))

    @property
    def last_time(self) -> float | None:
        """Time of the last recorded sample [s], None before the first."""
        return float(self.rows["t"][-1]) if self.rows["t"] else None

    @property
    def n_samples(self) -> int:
        return len(self.rows["t"])

    def finish(self, method: str, control: str, success: bool, message: str,
               stats: dict) -> Trajectory:
        nv = len(self.joint_names)
        arrays = {}
        for key, rows in self.rows.items():
            if key == "t":
                arrays[key] = np.array(rows, dtype=float).reshape(-1)
            elif key == "stuck":
                arrays[key] = np.array(rows, dtype=bool).reshape(-1, nv)
            else:
                arrays[key] = np.array(rows, dtype=float).reshape(-1, nv)
        traj = Trajectory(**arrays, events=sorted(self.events, key=lambda e: e.t),
                          joint_names=self.joint_names, method=method, control=control,
                          success=success, message=message, stats=stats)
        for o in self.observers:
            if hasattr(o, "on_end"):
                o.on_end(traj)
        return traj
