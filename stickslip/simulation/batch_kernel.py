"""The compiled body of a batch step: everything but ``abaInParallel``, over the copies.

Used by :mod:`.batch` when numba is installed, the friction model and the controller
have compiled laws (:mod:`.laws`), the controller's gravity term cancels
or is absent, and the model's tree packs (:mod:`.tree_kernel`). One step:

- :func:`batch_pre`: controller torque (less ``G``, which cancels) and slip friction;
- the driver calls ``abaInParallel`` on all copies;
- :func:`batch_post`: the free velocity, the box solve of copies with a joint at rest
  or crossing zero (``M^-1`` compiled), the divergence check, the state update and
  the recording.

The steps are those of the numpy path of :mod:`.batch` (and of the single ``timestep``
method); tests check that they agree. With more than one thread the copies are split
into slices run by numba's ``prange`` (:func:`batch_pre_threads`,
:func:`batch_post_threads`); with numba's OpenMP threading layer these are the same
OpenMP threads that ``abaInParallel`` uses, so the two hand over without contending.

Arrays, all C order: ``X`` (N_X, B, nv) float, the rows below; ``REC`` (6, n_rec, B, nv)
float, the recorded ``q, v, tau, f, stuck, q_step``; ``C`` (4, B) int64, per copy
``alive, status, solves, n_samples``; ``vmax`` (B,) the speed of a copy that diverged.
Each slice copies its copies' rows into arrays of its own: a view of a shared array
counts a reference on it, and threads doing so contend for that count.
"""

from __future__ import annotations

import numpy as np

from .box_kernel import NOT_SPD, OK, box_friction, box_friction_many
from .jit import njit, njit_inline, njit_threads, prange
from .laws import control_at, friction_at
from .tree_kernel import gravity_one, inverse_inertia_many, inverse_inertia_one, work_arrays

# rows of X
X_Q, X_V, X_U, X_SLIP, X_FSLIP, X_BOUND, X_TAU_IN, X_ACC, X_VNEXT, X_F, X_HELD, \
    X_HELD_PREV, X_EVENT = range(13)
N_X = 13
# X_EVENT: the step's event of each joint (at most one): none, stick, slip, reverse
EV_NONE, EV_STICK, EV_SLIP, EV_REVERSE = range(4)
# rows of REC
REC_Q, REC_V, REC_TAU, REC_F, REC_STUCK, REC_QSTEP = range(6)
# rows of C
C_ALIVE, C_STATUS, C_SOLVES, C_SAMPLES = range(4)
DIVERGED = 99  # status of a copy whose speed exceeded max_velocity (or is not finite)


@njit_inline
def _get(X, r, c, out) -> None:
    """``out = X[r, c]``, element by element (no view of the shared array)."""
    for i in range(out.shape[0]):
        out[i] = X[r, c, i]


@njit
def batch_pre(laws, Pc, Pf, X, qref, vref, a, b) -> None:
    """Controller torque ``u`` (without ``G``), slip friction and ``tau_in = u + f_slip``
    of copies ``a..b-1`` (``laws``: int64 ``[controller's Kernel.address, friction's]``
    of :mod:`.laws`; ``Pc``, ``Pf``: their per-copy parameter rows, (B, rows, nv))."""
    control_eval = control_at(laws[0], laws[1])
    friction_eval = friction_at(laws[2], laws[3])
    nv = X.shape[2]
    q, v, u, slip, fs, bd = (np.zeros(nv), np.zeros(nv), np.zeros(nv), np.zeros(nv),
                             np.zeros(nv), np.zeros(nv))
    P_c, P_f = np.zeros(Pc.shape[1:]), np.zeros(Pf.shape[1:])
    ref_q, ref_v = qref.copy(), vref.copy()
    for c in range(a, b):
        for r in range(P_c.shape[0]):
            for i in range(nv):
                P_c[r, i] = Pc[c, r, i]
        for r in range(P_f.shape[0]):
            for i in range(nv):
                P_f[r, i] = Pf[c, r, i]
        _get(X, X_Q, c, q)
        _get(X, X_V, c, v)
        control_eval(P_c, q, v, ref_q, ref_v, u)
        friction_eval(P_f, q, v, slip, fs, bd)
        for i in range(nv):
            X[X_U, c, i] = u[i]
            X[X_SLIP, c, i] = slip[i]
            X[X_FSLIP, c, i] = fs[i]
            X[X_BOUND, c, i] = bd[i]
            X[X_TAU_IN, c, i] = u[i] + fs[i]


@njit
def batch_post(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature,
               idx_q, idx_v, gravity, X, REC, C, vmax, dt, max_velocity, set_valued,
               hold_gravity, first, rec_row, torques, a, b) -> None:
    """The rest of the step for copies ``a..b-1`` (see the module docstring).

    ``hold_gravity``: a copy entirely at rest holds ``G(q) - u`` (the plant has gravity
    the controller does not cancel), else ``-u``. ``first``: step 0, which also records
    the initial state in row 0. ``rec_row``: the row the step's end state goes to, or -1.
    """
    nv = X.shape[2]
    # this slice's own copies of the read-only tree (see the module docstring)
    parent, kind, axis, R_place, t_place = (parent.copy(), kind.copy(), axis.copy(),
                                            R_place.copy(), t_place.copy())
    mass, lever, inertia, armature = mass.copy(), lever.copy(), inertia.copy(), armature.copy()
    idx_q, idx_v, gvec = idx_q.copy(), idx_v.copy(), gravity.copy()
    nj = parent.shape[0]
    R, p, A, Rj, t = work_arrays(nj)
    m, h, J, S6 = np.zeros(nj), np.zeros((nj, 3)), np.zeros((nj, 3, 3)), np.zeros((nj, 6))
    Minv, M, L = np.zeros((nv, nv)), np.zeros((nv, nv)), np.zeros((nv, nv))
    S = np.zeros((8 + 3 * nv, max(nv, 1)))
    Z = np.zeros((9, max(nv, 1)), np.int64)
    vfree, hold, held = np.zeros(nv), np.zeros(nv), np.zeros(nv, np.bool_)
    q, v, u, vnext, f = np.zeros(nv), np.zeros(nv), np.zeros(nv), np.zeros(nv), np.zeros(nv)
    fs, slip, bound, guess = np.zeros(nv), np.zeros(nv), np.zeros(nv), np.zeros(nv)
    for c in range(a, b):
        _get(X, X_Q, c, q)
        _get(X, X_V, c, v)
        _get(X, X_U, c, u)
        _get(X, X_FSLIP, c, fs)
        alive = C[C_ALIVE, c] != 0
        C[C_STATUS, c] = OK
        need, rest = False, True
        for i in range(nv):
            vfree[i] = v[i] + dt * X[X_ACC, c, i]
            vnext[i] = vfree[i]
            f[i] = fs[i]
            held[i] = False
            if v[i] != 0.0:
                rest = False
            sgn = 1.0 if v[i] > 0.0 else (-1.0 if v[i] < 0.0 else 0.0)
            if v[i] == 0.0 or vfree[i] * sgn <= 0.0:
                need = True
        if set_valued and need and alive:
            _get(X, X_BOUND, c, bound)
            solved = False
            if rest:  # held as a whole if the holding torque fits every box
                if hold_gravity:
                    gravity_one(parent, kind, axis, R_place, t_place, mass, lever, idx_q,
                                idx_v, gvec, q, hold, R, p, A, Rj, t, h, m)
                else:
                    for i in range(nv):
                        hold[i] = 0.0
                fits = True
                for i in range(nv):
                    hold[i] -= u[i]
                    if not abs(hold[i]) <= bound[i]:
                        fits = False
                if fits:
                    for i in range(nv):
                        vnext[i] = 0.0
                        f[i] = hold[i]
                        held[i] = True
                    solved = True
            if not solved:
                C[C_SOLVES, c] += 1
                _get(X, X_SLIP, c, slip)
                _get(X, X_HELD_PREV, c, guess)
                if inverse_inertia_one(parent, kind, axis, R_place, t_place, mass, lever,
                                       inertia, armature, idx_q, idx_v, q, Minv, M, L, R, p,
                                       A, Rj, t, m, h, J, S6):
                    status = box_friction(Minv, v, vfree, fs, slip, bound, dt, vnext, f,
                                          held, S, Z, guess)
                else:
                    status = NOT_SPD
                if status != OK:
                    C[C_STATUS, c] = status
                    C[C_ALIVE, c] = 0
                    alive = False
        for i in range(nv):
            X[X_VNEXT, c, i] = vnext[i]
            X[X_F, c, i] = f[i]
            X[X_HELD, c, i] = 1.0 if held[i] else 0.0
            event = EV_NONE  # (a copy diverging on this step still has its events)
            if alive and not first:
                if held[i] != (X[X_HELD_PREV, c, i] != 0.0):
                    event = EV_STICK if held[i] else EV_SLIP
                elif v[i] * vnext[i] < 0.0 and not held[i]:
                    event = EV_REVERSE
            X[X_EVENT, c, i] = event
        if first:  # row 0: the initial state with the torques of step 0
            for i in range(nv):
                REC[REC_Q, 0, c, i] = q[i]
                REC[REC_V, 0, c, i] = v[i]
                REC[REC_STUCK, 0, c, i] = 1.0 if (held[i] and v[i] == 0.0) else 0.0
                if torques:
                    REC[REC_TAU, 0, c, i] = u[i]
                    REC[REC_F, 0, c, i] = f[i]
                    REC[REC_QSTEP, 0, c, i] = q[i]
            C[C_SAMPLES, c] = 1
        if alive:
            speed = 0.0
            finite = True
            for i in range(nv):
                if not np.isfinite(vnext[i]):
                    finite = False
                speed = max(speed, abs(vnext[i]))
            if not (finite and speed <= max_velocity):
                C[C_STATUS, c] = DIVERGED
                C[C_ALIVE, c] = 0
                vmax[c] = speed if finite else np.nan
                alive = False
        if alive:
            if rec_row >= 0 and torques:
                for i in range(nv):
                    REC[REC_TAU, rec_row, c, i] = u[i]
                    REC[REC_F, rec_row, c, i] = f[i]
                    REC[REC_QSTEP, rec_row, c, i] = q[i]
            for i in range(nv):
                X[X_Q, c, i] = q[i] + dt * vnext[i]
                X[X_V, c, i] = vnext[i]
            if rec_row >= 0:
                for i in range(nv):
                    REC[REC_Q, rec_row, c, i] = X[X_Q, c, i]
                    REC[REC_V, rec_row, c, i] = vnext[i]
                    REC[REC_STUCK, rec_row, c, i] = 1.0 if held[i] else 0.0
                C[C_SAMPLES, c] += 1
        else:
            for i in range(nv):
                X[X_V, c, i] = 0.0  # a copy that stopped keeps its position, at rest


@njit_threads
def batch_pre_threads(laws, Pc, Pf, X, qref, vref, slices) -> None:
    """:func:`batch_pre` of every copy, one slice per ``prange`` iteration."""
    B = X.shape[1]
    for k in prange(slices):
        batch_pre(laws, Pc, Pf, X, qref, vref, k * B // slices, (k + 1) * B // slices)


@njit_threads
def batch_post_threads(parent, kind, axis, R_place, t_place, mass, lever, inertia,
                       armature, idx_q, idx_v, gravity, X, REC, C, vmax, dt, max_velocity,
                       set_valued, hold_gravity, first, rec_row, torques, slices) -> None:
    """:func:`batch_post` of every copy, one slice per ``prange`` iteration."""
    B = X.shape[1]
    for k in prange(slices):
        batch_post(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature,
                   idx_q, idx_v, gravity, X, REC, C, vmax, dt, max_velocity, set_valued,
                   hold_gravity, first, rec_row, torques, k * B // slices,
                   (k + 1) * B // slices)


@njit
def box_rows(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature, idx_q,
             idx_v, q, rows, Minv, spd, status, v, v_free, f_slip, slip, bound, dt, v_next, f,
             held, guess, a, b) -> None:
    """The numpy path's box solves (see :meth:`.batch._BatchRun._box`) of entries
    ``a..b-1`` of copies ``rows``: ``M^-1`` and :func:`~.box_kernel.box_friction_many`;
    the other arrays are those copies' rows, (K, ...)."""
    inverse_inertia_many(parent, kind, axis, R_place, t_place, mass, lever, inertia,
                         armature, idx_q, idx_v, q, rows[a:b], Minv[a:b], spd[a:b])
    for i in range(a, b):
        if not spd[i]:
            status[i] = NOT_SPD
    box_friction_many(Minv[a:b], v[a:b], v_free[a:b], f_slip[a:b], slip[a:b], bound[a:b],
                      dt, v_next[a:b], f[a:b], held[a:b], status[a:b], guess[a:b])


@njit_threads
def box_rows_threads(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature,
                     idx_q, idx_v, q, rows, Minv, spd, status, v, v_free, f_slip, slip,
                     bound, dt, v_next, f, held, guess, slices) -> None:
    """:func:`box_rows` of all ``rows``, one slice per ``prange`` iteration."""
    K = rows.shape[0]
    for k in prange(slices):
        box_rows(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature, idx_q,
                 idx_v, q, rows, Minv, spd, status, v, v_free, f_slip, slip, bound, dt,
                 v_next, f, held, guess, k * K // slices, (k + 1) * K // slices)
