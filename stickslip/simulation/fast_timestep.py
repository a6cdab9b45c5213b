"""The fast ``timestep`` loop: the same steps as :class:`~.timestep.TimestepSimulator`,
with the per-step work compiled (:mod:`.step_kernel`) and Pinocchio called only as
each step needs:

- a step on which every joint slides and none reaches zero velocity: one ``aba``;
- some joints at rest: ``computeMinverse`` and ``nonLinearEffects`` (the free
  velocity ``v + dt M^-1 (tau + f - nle)`` and the box solve share ``M^-1``);
- a sliding joint crossing zero: ``aba``, then ``computeMinverse`` for the box;
- every joint held: no call at all, when the controller compensates gravity with the
  plant's own model. Then ``G`` cancels between the controller's torque and the
  plant, so the dynamics run on a gravity-free copy of the model and the holding
  torque of a robot at rest is minus the rest of the controller's torque. ``G`` is
  added to the recorded torque after the loop, for the recorded samples only, in one
  call (:meth:`~.batch_terms.Pools.gravity`).

Selected automatically (``[simulation] loop = "auto"``) when numba is installed and
the friction model, controller and options are ones it supports
(:func:`unsupported_reason`); the trajectory's ``stats["loop"]`` says which loop ran.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import DivergenceError, SimulationError
from ..robot import Robot
from . import step_kernel as K
from .batch_terms import Pools
from .box_kernel import MESSAGES
from .closed_loop import ClosedLoop
from .jit import HAVE_NUMBA, INSTALL_HINT
from .laws import Kernel, controller_kernel, friction_kernel, without_gravity
from .options import SimulationOptions
from .recorder import Recorder

EVENT_CAPACITY = 4096
ROWS = 1 << 14  # recorded samples (and reference steps) held between flushes


def unsupported_reason(loop: ClosedLoop, options: SimulationOptions,
                       observers: tuple = ()) -> str | None:
    """Why the fast loop cannot run this closed loop (None if it can)."""
    if not HAVE_NUMBA:
        return f"numba is not installed ({INSTALL_HINT})"
    if options.friction_solver != "exact":
        return f"friction_solver = {options.friction_solver!r} (the fast loop solves exactly)"
    if any(hasattr(o, "on_sample") for o in observers):
        return "an observer wants each sample as it is computed"
    for kernel in (friction_kernel(loop.friction, nv=loop.nv),
                   controller_kernel(loop.controller, nv=loop.nv)):
        if isinstance(kernel, str):
            return kernel
    return None


class FastTimestepSimulator:
    """The compiled ``timestep`` loop; same interface as :class:`~.timestep.TimestepSimulator`."""

    def __init__(self, loop: ClosedLoop, options: SimulationOptions, recorder: Recorder) -> None:
        self.loop, self.opts, self.rec = loop, options, recorder
        self.stats: dict = {"steps": 0, "friction_solves": 0, "events": 0, "loop": "fast"}
        self._pools = Pools(1)  # caches the model's packed tree for G

    def _models(self, gravity: str) -> tuple[int, pin.Model, Robot | None]:
        """Gravity mode, the model the dynamics run on, and the model of the controller's G
        (``gravity``: the controller kernel's :attr:`~.laws.Kernel.gravity`)."""
        robot, ctrl = self.loop.robot, self.loop.controller
        if gravity == "none":
            return K.G_NONE, robot.model, None
        if gravity == "cancel":
            return K.G_CANCEL, without_gravity(robot.model), robot
        return K.G_NOMINAL, robot.model, ctrl.model

    def _reference_block(self, k0: int, rows: int) -> np.ndarray:
        """``[q_ref | v_ref]`` for steps ``k0 .. k0 + rows - 1`` (one row for a set-point)."""
        ref, dt = self.loop.reference, self.opts.dt
        times = [0.0] if ref.constant else [(k0 + k) * dt for k in range(rows)]
        rows = [ref.sample(t) for t in times]
        return np.array([np.concatenate([np.broadcast_to(r.q, (self.loop.nv,)),
                                         np.broadcast_to(r.v, (self.loop.nv,))])
                         for r in rows], dtype=float)

    def run(self, q0: np.ndarray, v0: np.ndarray) -> tuple[bool, str]:
        loop, opts = self.loop, self.opts
        nv, dt = loop.nv, opts.dt
        n_steps = opts.n_steps
        every = opts.record_every
        n_rec = 1 + n_steps // every + (1 if n_steps % every else 0)
        fric = friction_kernel(loop.friction, nv=nv)
        ctrl = controller_kernel(loop.controller, nv=nv)
        if not (isinstance(fric, Kernel) and isinstance(ctrl, Kernel)):
            raise SimulationError(f"the fast loop cannot run: {unsupported_reason(loop, opts)}")
        nf, nc = fric.P.shape[0], ctrl.P.shape[0]
        gmode, model, g_robot = self._models(ctrl.gravity)
        data = model.createData()

        W = np.zeros((K.R_PARAM + nc + nf + 8 + 3 * nv, max(nv, 3)))
        W[K.R_Q, :nv], W[K.R_V, :nv] = q0, v0
        W[K.R_SCALARS, K.S_DT], W[K.R_SCALARS, K.S_MAX_VELOCITY] = dt, opts.max_velocity
        W[K.R_PARAM:K.R_PARAM + nc, :nv] = ctrl.P
        W[K.R_PARAM + nc:K.R_PARAM + nc + nf, :nv] = fric.P
        # Fixed-size buffers however long the run: the kernel asks for them to be
        # emptied (REQ_FLUSH) and the reference block refilled (REQ_REF).
        rec_cap = min(n_rec, ROWS)
        ref_rows = 1 if loop.reference.constant else min(n_steps + 1, ROWS)
        ints = np.zeros(K.N_INTS + 10 * nv, np.int64)
        ev_cap = EVENT_CAPACITY + 4 * nv
        ref0 = rec_cap + ev_cap
        ints[K.I_NSTEPS], ints[K.I_EVERY] = n_steps, every
        ints[K.I_NF], ints[K.I_NC], ints[K.I_GRAVITY] = nf, nc, gmode
        ints[K.I_SMOOTH] = fric.smooth
        ints[K.I_FRICTION_LAW:K.I_FRICTION_LAW + 2] = fric.address
        ints[K.I_CONTROL_LAW:K.I_CONTROL_LAW + 2] = ctrl.address
        ints[K.I_NV], ints[K.I_EV0], ints[K.I_EVCAP] = nv, rec_cap, ev_cap
        ints[K.I_REF0], ints[K.I_NREF], ints[K.I_SCRATCH] = ref0, ref_rows, K.N_INTS
        BUF = np.zeros((ref0 + ref_rows, 1 + 8 * nv))
        BUF[ref0:, :2 * nv] = self._reference_block(0, ref_rows)
        self._ev = BUF[rec_cap:ref0, :3]
        q, v, tau_in = W[K.R_Q, :nv], W[K.R_V, :nv], W[K.R_TAU_IN, :nv]
        vec, mat = np.zeros(nv), np.zeros((nv, nv))
        if g_robot is not None and gmode == K.G_NOMINAL:
            g_model, g_data = g_robot.model, g_robot.model.createData()

        aba, minv, nle, grav = (pin.aba, pin.computeMinverse, pin.nonLinearEffects,
                                pin.computeGeneralizedGravity)
        advance = K.advance
        DONE, ABA, MINV_NLE, MINV, GNOM = (K.REQ_DONE, K.REQ_ABA, K.REQ_MINV_NLE, K.REQ_MINV,
                                           K.REQ_GNOM)
        try:
            request = advance(W, ints, BUF, vec, mat)
            while request != DONE:
                if request == MINV_NLE:
                    mat = minv(model, data, q)
                    vec = nle(model, data, q, v)
                elif request == ABA:
                    vec = aba(model, data, q, v, tau_in)
                elif request == MINV:
                    mat = minv(model, data, q)
                elif request == GNOM:
                    vec = grav(g_model, g_data, q)
                elif request == K.REQ_FLUSH:
                    self._flush_events(ints)
                    self._store(BUF[:ints[K.I_ROW]], nv, gmode, g_robot)
                    ints[K.I_ROW] = 0
                elif request == K.REQ_REF:
                    k = int(ints[K.I_K])
                    BUF[ref0:, :2 * nv] = self._reference_block(k, ref_rows)
                    ints[K.I_REFK0] = k
                elif request == K.REQ_DIVERGED:  # the same message as the general loop
                    k = int(ints[K.I_K])
                    if k > 0 and k % every:  # keep the last finite state, off the grid
                        self._record_last(W, BUF, ints, k * dt, nv)
                    t_next = ints[K.I_K] * dt + dt
                    vmax = W[K.R_SCALARS, K.S_VMAX]
                    raise DivergenceError.too_fast(t_next, vmax, opts.max_velocity)
                else:  # REQ_ERROR
                    raise SimulationError(MESSAGES[int(ints[K.I_ERROR])])
                request = advance(W, ints, BUF, vec, mat)
        finally:
            self._flush_events(ints)
            self._store(BUF[:ints[K.I_ROW]], nv, gmode, g_robot)
            self.stats.update(steps=int(ints[K.I_STEPS]),
                              friction_solves=int(ints[K.I_SOLVES]),
                              events=int(ints[K.I_EVENTS]))
        return True, ""

    @staticmethod
    def _record_last(W: np.ndarray, BUF: np.ndarray, ints: np.ndarray, t: float,
                     nv: int) -> None:
        """Append the state at ``t`` with the torques of the step that led to it."""
        if ints[K.I_ROW] >= ints[K.I_EV0]:
            return  # the buffer is full: the caller flushes it first (cannot happen here)
        row = BUF[ints[K.I_ROW]]
        row[0] = t
        for j, src in enumerate((K.R_Q, K.R_V, K.R_TAU_LAST, K.R_F_LAST, K.R_HELD_LAST,
                                 K.R_QREF, K.R_VREF, K.R_QSTEP)):
            row[1 + j * nv:1 + (j + 1) * nv] = W[src, :nv]
        ints[K.I_ROW] += 1

    def _flush_events(self, ints: np.ndarray) -> None:
        kinds = ("stick", "slip", "reverse")
        for t, joint, kind in self._ev[:ints[K.I_NEV]]:
            self.rec.event(t, int(joint), kinds[int(kind)])
        ints[K.I_NEV] = 0

    def _store(self, rows: np.ndarray, nv: int, gmode: int, g_robot: Robot | None) -> None:
        """Hand the recorded samples to the recorder, adding ``G`` where it cancelled."""
        cols = [rows[:, 1 + j * nv:1 + (j + 1) * nv] for j in range(8)]
        q, v, tau, f, stuck, q_ref, v_ref, q_step = cols
        tau = tau.copy()
        if gmode == K.G_CANCEL and len(rows) and g_robot is not None:
            tau += self._pools.gravity(g_robot.model, q_step)
        self.rec.extend(rows[:, 0], q, v, tau, f, stuck != 0.0, q_ref, v_ref)

