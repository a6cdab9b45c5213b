"""Batch runs of the ``timestep`` method: B copies of one closed loop, stepped together.

Each copy may start from its own state and carry its own controller and friction
parameters (arrays with a leading batch axis, ``(B, nv)`` or ``(B, 1)``; the friction
models and controllers broadcast over it). One step for all copies:

1. the controller torque and the slip friction, vectorized over ``(B, nv)``;
2. ``v_free = v + dt aba(q, v, tau + f_slip)`` with ``abaInParallel`` (``threads``
   threads over a ``pin.ModelPool``);
3. copies with a joint at rest or crossing zero get the box solve of the single
   ``timestep`` method: a copy entirely at rest whose holding torque fits every box
   is held as a whole, vectorized; for the others ``M^-1`` (one compiled call,
   :func:`~.tree_kernel.inverse_inertia_many`, or ``computeMinverse`` per copy where it
   does not apply) and one compiled call (:func:`~.box_kernel.box_friction_many`) solve
   all their boxes;
4. ``q += dt v_next``; samples are recorded every ``record_every`` steps.

When the controller compensates gravity with the plant's own model (``pd_gravity``,
``cai_song_regulator``), ``G`` cancels: the copies run on a gravity-free copy of the
model and ``G`` is added to the recorded torques afterwards, in one call
(:meth:`~.batch_terms.Pools.gravity`), as in the single-robot fast loop. Each copy
follows the same steps, to rounding, as a single ``timestep`` run with its parameters.

Two paths run these steps. Where numba is installed, the friction model and the
controller have compiled versions (the laws of the single fast loop) and the
controller's gravity term cancels or is absent, every step but ``abaInParallel`` runs
compiled (:mod:`.batch_kernel`), the copies split over the threads by numba's
``prange``; ``stats["compiled"]`` says so. Elsewhere, or with ``simulation.loop =
"general"``, the numpy path above runs, with its box solves and ``G`` compiled where the
tree packs (``loop = "fast"`` asks for the compiled step or an error saying why not).
Tests check the two paths agree.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from ..results import BatchTrajectory
from ..exceptions import DivergenceError, ParameterError
from . import batch_kernel as BK
from .budget import check_budget
from .batch_terms import BatchTerms, Pools
from .box_kernel import MESSAGES, OK, box_friction_many
from .closed_loop import ClosedLoop
from .jit import HAVE_NUMBA, threading_layer, use_threads
from .model_kernels import (
    GRAVITY_CONTROLLERS,
    cancels_gravity,
    pack_controller,
    pack_friction,
    without_gravity,
)
from .options import SimulationOptions

#: controllers whose torque law broadcasts over (B, nv) with the batch's dynamics terms
#: (G by Pools.gravity, nle by rneaInParallel; the tracking family's matrices M, C and the computed
#: torque's single-robot RNEA do not batch)
BATCH_CONTROLLERS = ("pd", "pd_gravity", "cai_song_regulator", "bang_bang",
                     "friction_feedforward")


def unsupported_reason(loop: ClosedLoop, options: SimulationOptions) -> str | None:
    """Why a batch run cannot simulate ``loop`` with ``options`` (None if it can)."""
    if options.method != "timestep":
        return f"they use method = 'timestep', not {options.method!r}"
    if options.friction_solver != "exact":
        return "they use friction_solver = 'exact'"
    if loop.stateful or loop.nc:
        return "friction or controllers with internal state (LuGre, integrators) do not batch"
    ctrl = loop.controller
    if ctrl.name not in BATCH_CONTROLLERS:
        return (f"controller '{ctrl.name}' does not batch (these do: "
                f"{', '.join(BATCH_CONTROLLERS)})")
    if ctrl.gravity_model is not None:
        return "a controller with an Appendix-A gravity estimate does not batch"
    return None


def simulate_batch(loop: ClosedLoop, q0: np.ndarray, v0: np.ndarray,
                   options: SimulationOptions, threads: int = 1,
                   params: dict | None = None, record_torques: bool = True) -> BatchTrajectory:
    """Simulate B copies of ``loop`` with the ``timestep`` method.

    Args:
        loop: the closed loop; its friction and controller parameters may be (B, nv).
        q0, v0: initial states, (B, nv).
        options: simulation options (``method`` must be ``"timestep"``, exact solve).
        threads: threads for Pinocchio's parallel algorithms.
        params: the per-copy parameters, kept in the result for reference.
        record_torques: record ``tau`` and ``tau_friction``; without them (NaN in the
            result) the run skips computing ``G`` for the recorded torques and records
            the state only, as ``mujoco.rollout`` does.

    Returns:
        A :class:`~stickslip.results.batch_trajectory.BatchTrajectory`.
    """
    reason = unsupported_reason(loop, options)
    if reason is not None:
        raise ParameterError(f"batch runs: {reason}; run these one by one")
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ParameterError(f"batch: 'threads' must be a positive integer, got {threads!r}")
    check_budget(options, loop.nv, len(q0), arrays=True)  # counts vs limits, before allocating
    start = time.perf_counter()
    batch = _BatchRun(loop, np.asarray(q0, float), np.asarray(v0, float), options,
                      int(threads), bool(record_torques))
    traj = batch.run()
    traj.params = dict(params or {})
    traj.stats["wall_time_s"] = time.perf_counter() - start
    return traj


def _any_rows(mask: np.ndarray) -> np.ndarray:
    """``mask.any(axis=1)`` for a (B, nv) mask, column by column (numpy reduces a short
    last axis slowly)."""
    out = mask[:, 0].copy()
    for j in range(1, mask.shape[1]):
        out |= mask[:, j]
    return out


class _BatchRun:
    def __init__(self, loop: ClosedLoop, q0: np.ndarray, v0: np.ndarray,
                 opts: SimulationOptions, threads: int, record_torques: bool = True) -> None:
        self.loop, self.opts, self.record_torques = loop, opts, record_torques
        self.B, self.nv = q0.shape
        self.q, self.v = q0.copy(), v0.copy()
        self.pools = Pools(threads)
        self.cancel = cancels_gravity(loop)
        self.model = without_gravity(loop.robot.model) if self.cancel else loop.robot.model
        self.data = self.model.createData()
        self.tree = self.pools.tree(self.model)  # M^-1 for the box solves, if it applies
        self.kernels = self._kernels()

    def _kernels(self) -> tuple[int, np.ndarray, int, np.ndarray] | None:
        """The compiled step's packed controller and friction, or None for the numpy
        path: ``simulation.loop = "general"``, or the compiled step does not apply (then
        ``loop = "fast"`` is an error saying why)."""
        if self.opts.loop == "general":
            return None
        packs, why = self._compiled_packs()
        if why is not None and self.opts.loop == "fast":
            raise ParameterError(f"batch runs: loop = 'fast' is not available: {why}; "
                                 "use loop = 'auto' or 'general'")
        return packs

    def _compiled_packs(self) -> tuple[tuple | None, str | None]:
        loop = self.loop
        if self.tree is None:
            return None, ("numba is not installed" if not HAVE_NUMBA else
                          "the model has joints other than 1-DOF revolute and prismatic")
        ctrl = pack_controller(loop.controller, self.nv, self.B)
        if ctrl is None:
            return None, f"controller {type(loop.controller).__name__} has no compiled kernel"
        fric = pack_friction(loop.friction, self.nv, self.B)
        if fric is None:
            return None, f"friction {type(loop.friction).__name__} has no compiled kernel"
        if isinstance(loop.controller, GRAVITY_CONTROLLERS) and not self.cancel:
            return None, "the controller compensates gravity with a model other than the plant's"
        return (*ctrl, *fric), None

    def _hold_rest(self, rows: np.ndarray, tau: np.ndarray,
                   bound: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Copies entirely at rest: the holding torque ``nle - tau`` and whether it fits."""
        if self.cancel:
            hold = -tau[rows]
        else:
            hold = self.pools.gravity(self.model, self.q[rows]) - tau[rows]
        return hold, np.all(np.abs(hold) <= bound[rows], axis=1)

    def _box(self, rows, v_free, f_slip, slip, bound, v_next, f, held, alive, messages,
             guess):
        """Box solves of the copies in ``rows``, written into ``v_next, f, held``."""
        K, nv, dt = rows.size, self.nv, self.opts.dt
        Minv = np.empty((K, nv, nv))
        status = np.zeros(K, np.int64)
        vk, vf, fs, sl, bd = (x[rows] for x in (self.v, v_free, f_slip, slip, bound))
        gk = guess[rows].astype(float)
        vn, fk = np.zeros((K, nv)), np.zeros((K, nv))
        hk = np.zeros((K, nv), bool)
        if self.tree is None:
            minv, model, data, q = pin.computeMinverse, self.model, self.data, self.q
            for i, b in enumerate(rows):
                Minv[i] = minv(model, data, q[b])
            box_friction_many(Minv, vk, vf, fs, sl, bd, dt, vn, fk, hk, status, gk)
        else:  # compiled throughout, on numba's threads (one: see _run_compiled)
            spd = np.empty(K, bool)
            args = (*self.tree, self.q, rows, Minv, spd, status, vk, vf, fs, sl, bd, dt, vn,
                    fk, hk, gk)
            with use_threads(self.pools.threads) as n:
                if n > 1:
                    BK.box_rows_threads(*args, n)
                else:
                    BK.box_rows(*args, 0, K)
        ok = status == OK  # a copy whose solve failed keeps its slip step, as compiled
        v_next[rows[ok]], f[rows[ok]], held[rows[ok]] = vn[ok], fk[ok], hk[ok]
        for i in np.flatnonzero(~ok):
            b = rows[i]
            alive[b] = False
            messages[b] = MESSAGES[int(status[i])]

    def run(self) -> BatchTrajectory:
        if self.kernels is None:
            return self._run_numpy()
        with use_threads(self.pools.threads) as threads:
            return self._run_compiled(threads)

    def _run_compiled(self, threads: int) -> BatchTrajectory:
        """The steps of :meth:`_run_numpy` with all but ``abaInParallel`` compiled
        (:mod:`.batch_kernel`), the copies split over the batch's threads."""
        loop, opts, B, nv = self.loop, self.opts, self.B, self.nv
        dt, every, n_steps = opts.dt, opts.record_every, opts.n_steps
        n_rec = 1 + n_steps // every + (1 if n_steps % every else 0)
        ckind, Pc, fkind, Pf = self.kernels  # type: ignore[misc]
        X = np.zeros((BK.N_X, B, nv))
        X[BK.X_Q], X[BK.X_V] = self.q, self.v
        REC = np.full((6, n_rec, B, nv), np.nan)
        C = np.zeros((4, B), np.int64)
        C[BK.C_ALIVE] = 1
        vmax = np.zeros(B)
        t_rec, q_ref, v_ref = np.zeros(n_rec), np.zeros((n_rec, nv)), np.zeros((n_rec, nv))
        messages = [""] * B
        failed_at = np.full(B, np.nan)
        events: list[tuple[np.ndarray, ...]] = []
        tree, gravity = self.tree, self.model.gravity.linear.copy()
        flags = (loop.set_valued, not self.cancel)  # set-valued; holding needs G
        torques, max_velocity = self.record_torques, opts.max_velocity
        # One thread: the plain kernels, not numba's parallel layer: a worker process
        # forked after its parent used that layer is terminated if it uses it too, so
        # single-thread runs (as in the sweep engines' workers) keep off it.
        if threads > 1:
            def pre(*args):
                BK.batch_pre_threads(*args, threads)

            def post(*args):
                BK.batch_post_threads(*args, threads)
        else:
            def pre(*args):
                BK.batch_pre(*args, 0, B)

            def post(*args):
                BK.batch_post(*args, 0, B)
        q, v, acc = X[BK.X_Q], X[BK.X_V], X[BK.X_ACC]
        row = 1
        for k in range(n_steps):
            t = k * dt
            ref = loop.reference.sample(t)
            qref = np.ascontiguousarray(np.broadcast_to(ref.q, (nv,)), dtype=float)
            vref = np.ascontiguousarray(np.broadcast_to(ref.v, (nv,)), dtype=float)
            if k == 0:
                t_rec[0], q_ref[0], v_ref[0] = t, qref, vref
            pre(ckind, Pc, fkind, Pf, X, qref, vref)
            self.pools.aba(self.model, q, v, X[BK.X_TAU_IN], acc)
            v_before = v.copy() if k else v
            rec_row = row if ((k + 1) % every == 0 or k + 1 == n_steps) else -1
            post(*tree, gravity, X, REC, C, vmax, dt, max_velocity, *flags, k == 0, rec_row,
                 torques)
            status = C[BK.C_STATUS]
            failed = np.flatnonzero(status)
            for b in failed:
                if status[b] == BK.DIVERGED:
                    messages[b] = str(DivergenceError.too_fast(t + dt, float(vmax[b]),
                                                               max_velocity))
                    failed_at[b] = t + dt
                else:  # the box solve failed
                    messages[b] = MESSAGES[int(status[b])]
                    failed_at[b] = t
            if k:
                self._events(events, t, X[BK.X_EVENT], v_before)
            X[BK.X_HELD_PREV] = X[BK.X_HELD]
            if rec_row >= 0:
                ref_next = loop.reference.sample(t + dt)
                t_rec[row], q_ref[row], v_ref[row] = t + dt, ref_next.q, ref_next.v
                row += 1
            if not C[BK.C_ALIVE].any():
                break
        return self._result(REC[BK.REC_Q], REC[BK.REC_V], REC[BK.REC_TAU], REC[BK.REC_F],
                            REC[BK.REC_STUCK] == 1.0, REC[BK.REC_QSTEP], t_rec, q_ref, v_ref,
                            C[BK.C_SAMPLES].copy(), C[BK.C_ALIVE] != 0, messages, events,
                            C[BK.C_SOLVES].copy(), failed_at)

    def _run_numpy(self) -> BatchTrajectory:
        loop, opts, B, nv = self.loop, self.opts, self.B, self.nv
        dt, every = opts.dt, opts.record_every
        n_steps = opts.n_steps
        n_rec = 1 + n_steps // every + (1 if n_steps % every else 0)
        shape = (n_rec, B, nv)  # sample-major while stepping (contiguous writes)
        Q, V, TAU, F, QSTEP = (np.full(shape, np.nan) for _ in range(5))
        torques = self.record_torques
        STUCK = np.zeros(shape, bool)
        t_rec, q_ref, v_ref = np.zeros(n_rec), np.zeros((n_rec, nv)), np.zeros((n_rec, nv))
        n_samples = np.zeros(B, np.int64)
        alive = np.ones(B, bool)
        messages = [""] * B
        failed_at = np.full(B, np.nan)  # [s] when each copy stopped
        solves = np.zeros(B, np.int64)
        events: list[tuple[np.ndarray, ...]] = []
        acc = np.empty((B, nv))
        held_prev = None
        q, v = self.q, self.v
        row = 0
        for k in range(n_steps):
            t = k * dt
            terms = BatchTerms(loop.robot, q, v, self.pools, gravity_free=self.cancel)
            tau, ref = loop.control(t, q, v, terms, np.zeros(0))
            tau = np.broadcast_to(tau, (B, nv))
            moving = v != 0.0
            sgn = np.sign(v)
            slip = np.broadcast_to(loop.friction.tau_slip(q, v), (B, nv))
            if loop.set_valued:
                f_slip = np.where(moving, -sgn * slip, 0.0)
            else:
                f_slip = np.broadcast_to(loop.friction.slip_torque(q, v), (B, nv))
            self.pools.aba(self.model, q, v, tau + f_slip, acc)
            v_free = v + dt * acc
            v_next, f = v_free, f_slip.copy()
            held = np.zeros((B, nv), bool)
            if loop.set_valued:
                need = np.flatnonzero(_any_rows(~moving | (v_free * sgn <= 0.0)) & alive)
                if need.size:
                    v_next = v_free.copy()
                    bound = np.broadcast_to(loop.friction.tau_max(q), (B, nv))
                    rest = need[~_any_rows(moving[need])]
                    if rest.size:
                        hold, fits = self._hold_rest(rest, tau, bound)
                        ok = rest[fits]
                        v_next[ok], f[ok], held[ok] = 0.0, hold[fits], True
                        need = np.setdiff1d(need, ok, assume_unique=True)
                    if need.size:
                        solves[need] += 1
                        self._box(need, v_free, f_slip, slip, bound, v_next, f, held, alive,
                                  messages, held if held_prev is None else held_prev)
            if k == 0:
                Q[0], V[0], STUCK[0] = q, v, held & (v == 0)
                if torques:
                    TAU[0], F[0], QSTEP[0] = tau, f, q
                t_rec[0], q_ref[0], v_ref[0] = t, ref.q, ref.v
                n_samples[:] = 1
                row = 1
            else:
                self._events(events, t,
                             self._event_codes(held_prev, held, v, v_next, alive), v)
            held_prev = held
            speed = np.abs(v_next)
            if speed.max() <= opts.max_velocity:  # False if any is NaN
                bad = np.zeros(B, bool)
            else:
                bad = alive & ~(np.all(np.isfinite(v_next), axis=1)
                                & (np.max(speed, axis=1) <= opts.max_velocity))
            for b in np.flatnonzero(bad):
                vmax = float(np.max(np.abs(v_next[b])))
                messages[b] = str(DivergenceError.too_fast(t + dt, vmax, opts.max_velocity))
            alive &= ~bad
            everyone = bool(alive.all())
            if not everyone:  # when the copies that stopped now did
                newly = ~alive & np.isnan(failed_at)
                failed_at[newly] = np.where(bad[newly], t + dt, t)  # t: box solve failed
            q_step = q
            if everyone:
                q, v = q + dt * v_next, v_next
            else:  # copies that stopped keep their last state
                q = np.where(alive[:, None], q + dt * v_next, q)
                v = np.where(alive[:, None], v_next, 0.0)
            self.q, self.v = q, v
            if (k + 1) % every == 0 or k + 1 == n_steps:
                ref_next = loop.reference.sample(t + dt)
                if everyone:
                    Q[row], V[row], STUCK[row] = q, v, held
                    if torques:
                        TAU[row], F[row], QSTEP[row] = tau, f, q_step
                else:
                    live = alive
                    Q[row, live], V[row, live], STUCK[row, live] = q[live], v[live], held[live]
                    if torques:
                        TAU[row, live], F[row, live] = tau[live], f[live]
                        QSTEP[row, live] = q_step[live]
                live = slice(None) if everyone else alive
                t_rec[row], q_ref[row], v_ref[row] = t + dt, ref_next.q, ref_next.v
                n_samples[live] += 1
                row += 1
            if not alive.any():
                break
        return self._result(Q, V, TAU, F, STUCK, QSTEP, t_rec, q_ref, v_ref, n_samples,
                            alive, messages, events, solves, failed_at)

    def _result(self, Q, V, TAU, F, STUCK, QSTEP, t_rec, q_ref, v_ref, n_samples, alive,
                messages, events, solves, failed_at) -> BatchTrajectory:
        """The run's :class:`BatchTrajectory` from its sample-major (N, B, nv) buffers."""
        if self.cancel and self.record_torques:
            self._add_gravity(TAU, QSTEP)
        # (B, N, nv) views of the sample-major buffers (no copy)
        Q, V, TAU, F, STUCK = (X.transpose(1, 0, 2) for X in (Q, V, TAU, F, STUCK))
        ev = [np.concatenate(parts) if parts else np.zeros(0)
              for parts in zip(*events, strict=True)] if events else [np.zeros(0)] * 4
        order = np.argsort(ev[1], kind="stable")
        stats = {"steps": self.opts.n_steps, "friction_solves": solves.tolist(),
                 "loop": "batch", "compiled": self.kernels is not None,
                 "threads": self.pools.threads, "batch": self.B,
                 "record_torques": self.record_torques,
                 "failed_at": [None if np.isnan(x) else float(x) for x in failed_at]}
        if self.kernels is not None:
            stats["threading_layer"] = threading_layer()
        return BatchTrajectory(
            t_rec, Q, V, TAU, F, STUCK, q_ref, v_ref, n_samples, alive.copy(),
            message=messages, event_copy=ev[0][order].astype(int), event_t=ev[1][order],
            event_joint=ev[2][order].astype(int), event_kind=ev[3][order].astype(int),
            joint_names=self.loop.robot.joint_names, stats=stats)

    @staticmethod
    def _event_codes(held_prev, held, v, v_next, alive) -> np.ndarray:
        """Each joint's event of the step, as the compiled step codes them (``EV_*``):
        a held flag that changed (stick or slip), else a reversal."""
        E = np.zeros(held.shape, np.int8)
        E[(v * v_next < 0) & ~held & alive[:, None]] = BK.EV_REVERSE
        changed = (held != held_prev) & alive[:, None]
        E[changed] = np.where(held[changed], BK.EV_STICK, BK.EV_SLIP)
        return E

    def _events(self, events, t, E, v) -> None:
        """Append the step's events from their codes ``E`` (B, nv): held changes, then
        reversals, each in copy and joint order; a stick of a moving joint at ``t + dt``."""
        if not E.any():
            return
        b, j = np.nonzero(E)
        kind = E[b, j].astype(int)
        for group in (kind != BK.EV_REVERSE, kind == BK.EV_REVERSE):
            if group.any():
                bg, jg, kg = b[group], j[group], kind[group]
                late = (kg == BK.EV_STICK) & (v[bg, jg] != 0.0)
                events.append((bg, np.where(late, t + self.opts.dt, t), jg, kg - 1))

    def _add_gravity(self, TAU: np.ndarray, QSTEP: np.ndarray) -> None:
        """``TAU += G(QSTEP)`` on every valid sample, in one call (:meth:`Pools.gravity`)."""
        valid = ~np.isnan(QSTEP[..., 0])
        model = self.loop.robot.model
        if valid.all():
            TAU += self.pools.gravity(model, QSTEP.reshape(-1, self.nv)).reshape(TAU.shape)
        elif valid.any():
            TAU[valid] += self.pools.gravity(model, QSTEP[valid])
