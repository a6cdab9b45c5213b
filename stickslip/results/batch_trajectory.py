"""The result of a batch run: B copies of one experiment, batch-major arrays.

Shape convention: ``t`` is ``(N,)``; ``q, v, tau, tau_friction`` are ``(B, N, nv)`` and
``stuck`` ``(B, N, nv)`` bool; the shared reference ``q_ref, v_ref`` is ``(N, nv)``.
The arrays may be views of sample-major buffers (not C-contiguous). ``tau`` and
``tau_friction`` are NaN when the run was asked not to record them. A copy that
diverged stops there: ``n_samples[b]`` counts its valid samples, the rest
of its rows are NaN (``stuck`` False), ``success[b]`` is False and ``message[b]`` says
why. :meth:`BatchTrajectory.copy` returns one copy as a plain
:class:`~stickslip.results.trajectory.Trajectory`.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .io import atomic_path, json_default
from .trajectory import ARRAYS, EVENT_KINDS, Event, Samples, Trajectory

BATCH_ARRAYS = ARRAYS + ("n_samples", "success")


@dataclass
class BatchTrajectory(Samples):
    """B simulated copies (see the module docstring for shapes).

    Attributes:
        t: sample times [s], (N,).
        q, v, tau, tau_friction: per copy and sample, (B, N, nv).
        stuck: (B, N, nv) bool.
        q_ref, v_ref: the reference, (N, nv).
        n_samples: valid samples of each copy, (B,) int.
        success: (B,) bool.
        message: why each copy stopped early, or ``""``, length B.
        events: ``(copy, t, joint, kind)`` rows as four arrays ``event_copy`` (int),
            ``event_t``, ``event_joint`` (int), ``event_kind`` (index into
            ``EVENT_KINDS``), in time order.
        joint_names, method, control: as in :class:`~stickslip.results.trajectory.Trajectory`.
        params: the per-copy parameters the batch was run with (dotted keys).
        stats: counters (``steps``, ``friction_solves`` per copy, ``wall_time_s``, ...).
    """

    n_samples: np.ndarray
    success: np.ndarray
    message: list[str] = field(default_factory=list)
    event_copy: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    event_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    event_joint: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    event_kind: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    joint_names: tuple[str, ...] = ()
    method: str = "timestep"
    control: str = "sampled"
    params: dict[str, Any] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def B(self) -> int:
        return self.q.shape[0]

    @property
    def nv(self) -> int:
        return self.q.shape[2]

    def __len__(self) -> int:
        return self.B

    @property
    def final_q(self) -> np.ndarray:
        """Each copy's last valid position, (B, nv)."""
        return self.q[np.arange(self.B), np.maximum(self.n_samples - 1, 0)]

    def events_of_copy(self, b: int) -> list[Event]:
        sel = self.event_copy == b
        return [Event(float(t), int(j), EVENT_KINDS[int(k)]) for t, j, k in
                zip(self.event_t[sel], self.event_joint[sel], self.event_kind[sel],
                    strict=True)]

    def copy(self, b: int) -> Trajectory:
        """Copy ``b`` as a :class:`Trajectory` (its valid samples only)."""
        if not -self.B <= b < self.B:
            raise IndexError(f"copy {b} out of range for a batch of {self.B}")
        b %= self.B
        n = int(self.n_samples[b])
        stats = {k: (v[b] if isinstance(v, (list, np.ndarray)) else v)
                 for k, v in self.stats.items()}
        return Trajectory(self.t[:n].copy(), self.q[b, :n].copy(), self.v[b, :n].copy(),
                          self.tau[b, :n].copy(), self.tau_friction[b, :n].copy(),
                          self.stuck[b, :n].copy(), self.q_ref[:n].copy(),
                          self.v_ref[:n].copy(), self.events_of_copy(b), self.joint_names,
                          self.method, self.control, bool(self.success[b]),
                          self.message[b], stats)

    # ------------------------------------------------------------ save / load
    def save(self, path: str | os.PathLike) -> Path:
        """Write a compressed ``.npz`` (atomically)."""
        path = Path(path)
        meta = {"joint_names": list(self.joint_names), "method": self.method,
                "control": self.control, "message": self.message,
                "stats": self.stats, "param_keys": list(self.params)}
        arrays = {name: getattr(self, name) for name in BATCH_ARRAYS}
        arrays.update({f"param:{k}": np.asarray(v) for k, v in self.params.items()})
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, meta=json.dumps(meta, default=json_default),
                                event_copy=self.event_copy, event_t=self.event_t,
                                event_joint=self.event_joint, event_kind=self.event_kind,
                                **arrays)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> BatchTrajectory:
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {name: np.array(data[name]) for name in BATCH_ARRAYS}
            events = {k: np.array(data[k]) for k in ("event_copy", "event_t", "event_joint",
                                                     "event_kind")}
            params = {k: np.array(data[f"param:{k}"]) for k in meta["param_keys"]}
        return cls(**arrays, **events, message=list(meta["message"]),
                   joint_names=tuple(meta["joint_names"]), method=meta["method"],
                   control=meta["control"], params=params, stats=meta["stats"])

