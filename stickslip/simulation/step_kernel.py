"""The compiled body of the fast ``timestep`` loop: everything in a step but Pinocchio.

:func:`advance` runs steps of the ``timestep`` method (see :mod:`.timestep`) until it
needs a Pinocchio quantity; it then returns a request code, the driver
(:mod:`.fast_timestep`) makes that one call and hands the result back. Steps on which
every joint is held need no call at all and run back to back inside the kernel.

All state lives in preallocated arrays (no Python object per step):

- ``W`` (rows x width) float workspace, rows below; from row ``R_PARAM`` the
  controller's parameter rows (``IS[I_NC]`` of them), the friction's (``IS[I_NF]``),
  then the box solve's float work array (``8 + 3 nv`` rows);
- ``IS`` int64: counters and settings (indices below), then the box solve's integer
  work array (``10 nv``);
- ``BUF`` (rows, 1 + 8 nv) float: the recorded samples ``t | q | v | tau | f | stuck |
  q_ref | v_ref | q_step`` (``q_step``: the position at which ``tau`` was computed),
  then from row ``IS[I_EV0]`` the events ``t, joint, kind`` (0 stick, 1 slip,
  2 reverse), then from row ``IS[I_REF0]`` the reference samples ``[q_ref | v_ref]``
  (one row for a set-point, else a block of steps from ``IS[I_REFK0]``). The buffers
  have a fixed size however long the run: the kernel asks the driver to empty them
  (``REQ_FLUSH``) or refill the reference block (``REQ_REF``).

Few arguments, because each array passed from Python costs a fixed time per call.
"""

from __future__ import annotations

import numpy as np

from .box_kernel import OK, box_friction, symmetrize_upper
from .jit import njit
from .laws import control_at, friction_at

# W rows
R_Q, R_V, R_U, R_TAU_IN, R_F, R_SLIP, R_BOUND, R_VFREE, R_VNEXT, R_HELD, R_HELD_PREV, \
    R_FSLIP, R_TAU, R_SCALARS, R_QREF, R_VREF, R_QSTEP, R_ZERO, R_TAU_LAST, R_F_LAST, \
    R_HELD_LAST, R_PARAM = range(22)
S_DT, S_MAX_VELOCITY, S_VMAX = range(3)  # columns of the scalars row
# IS indices (the int64 array)
I_STAGE, I_K, I_NSTEPS, I_EVERY, I_ROW, I_NEV, I_NF, I_NC, I_GRAVITY, \
    I_SOLVES, I_EVENTS, I_ERROR, I_STEPS, I_NV, I_EV0, I_EVCAP, I_REF0, I_NREF, I_REFK0, \
    I_SCRATCH, I_SMOOTH = range(21)
I_FRICTION_LAW, I_CONTROL_LAW = 21, 23  # two slots each: the law's Kernel.address
N_INTS = 25
YIELD_EVERY = 1 << 16  # steps between returns to the driver (Ctrl-C, buffer flushes)
# gravity modes
G_CANCEL, G_NOMINAL, G_NONE = range(3)
# stages (where advance resumes) and requests (what the driver must compute)
ST_PRE, ST_GNOM, ST_ABA, ST_ABA_SMOOTH, ST_MINV_NLE, ST_MINV_REST, ST_MINV_BOX = range(7)
_TORQUES, _BOX, _FINISH = 100, 101, -1  # internal stages, never stored
REQ_DONE, REQ_ABA, REQ_MINV_NLE, REQ_MINV, REQ_GNOM, REQ_FLUSH, REQ_DIVERGED, \
    REQ_ERROR, REQ_REF = range(9)


@njit
def _record(W, IS, REC, row, t, nv) -> None:
    REC[row, 0] = t
    for i in range(nv):
        REC[row, 1 + i] = W[R_Q, i]
        REC[row, 1 + nv + i] = W[R_V, i]
        REC[row, 1 + 2 * nv + i] = W[R_TAU, i]
        REC[row, 1 + 3 * nv + i] = W[R_F, i]
        REC[row, 1 + 4 * nv + i] = W[R_HELD, i]
        REC[row, 1 + 5 * nv + i] = W[R_QREF, i]
        REC[row, 1 + 6 * nv + i] = W[R_VREF, i]
        REC[row, 1 + 7 * nv + i] = W[R_QSTEP, i]


@njit
def _event(EV, IS, t, joint, kind) -> None:
    n = IS[I_NEV]
    EV[n, 0] = t
    EV[n, 1] = joint
    EV[n, 2] = kind
    IS[I_NEV] = n + 1


@njit
def _ref(W, IS, REF, j, nv) -> None:
    """The reference at step ``j``: one row for a set-point, else row ``j - IS[I_REFK0]`` of
    the block the driver filled (it refills on ``REQ_REF``)."""
    row = min(j - IS[I_REFK0], REF.shape[0] - 1)
    for i in range(nv):
        W[R_QREF, i] = REF[row, i]
        W[R_VREF, i] = REF[row, nv + i]


@njit
def _hold_all(W, nle, nv) -> bool:
    """Everything at rest: held by ``f = nle - tau`` if that fits every box."""
    for i in range(nv):
        if abs(nle[i] - W[R_TAU, i]) > W[R_BOUND, i]:
            return False
    for i in range(nv):
        W[R_F, i] = nle[i] - W[R_TAU, i]
        W[R_VNEXT, i] = 0.0
        W[R_HELD, i] = 1.0
    return True


@njit
def _finish(W, IS, REF, REC, EV, nv) -> int:
    """Events, divergence check, semi-implicit Euler update, recording. Returns a request
    (``REQ_DIVERGED``/``REQ_FLUSH``) or -1 to go on."""
    k = IS[I_K]
    dt = W[R_SCALARS, S_DT]
    t = k * dt
    if k == 0:
        for i in range(nv):
            W[R_QSTEP, i] = W[R_Q, i]
        stuck = np.empty(nv)
        for i in range(nv):
            stuck[i] = W[R_HELD, i]
            W[R_HELD, i] = W[R_HELD, i] if W[R_V, i] == 0.0 else 0.0
        _record(W, IS, REC, 0, t, nv)
        for i in range(nv):
            W[R_HELD, i] = stuck[i]
        IS[I_ROW] = 1
    else:
        for i in range(nv):
            held, before = W[R_HELD, i] != 0.0, W[R_HELD_PREV, i] != 0.0
            if held != before:
                if held:
                    _event(EV, IS, t + (dt if W[R_V, i] != 0.0 else 0.0), i, 0)
                else:
                    _event(EV, IS, t, i, 1)
                IS[I_EVENTS] += 1
        for i in range(nv):
            if W[R_V, i] * W[R_VNEXT, i] < 0.0 and W[R_HELD, i] == 0.0:
                _event(EV, IS, t, i, 2)
    vmax = 0.0
    finite = True
    for i in range(nv):
        W[R_HELD_PREV, i] = W[R_HELD, i]
        x = W[R_VNEXT, i]
        if not np.isfinite(x):
            finite = False
        vmax = max(vmax, abs(x))
    if not finite or not vmax <= W[R_SCALARS, S_MAX_VELOCITY]:
        W[R_SCALARS, S_VMAX] = vmax if finite else np.nan
        return REQ_DIVERGED
    for i in range(nv):
        W[R_QSTEP, i] = W[R_Q, i]
        W[R_Q, i] = W[R_Q, i] + dt * W[R_VNEXT, i]
        W[R_V, i] = W[R_VNEXT, i]
        # the torques that led to the new state, for a sample off the grid on divergence
        W[R_TAU_LAST, i] = W[R_TAU, i]
        W[R_F_LAST, i] = W[R_F, i]
        W[R_HELD_LAST, i] = W[R_HELD, i]
    k += 1
    IS[I_K] = k
    IS[I_STEPS] += 1
    if k % IS[I_EVERY] == 0 or k == IS[I_NSTEPS]:
        _ref(W, IS, REF, k, nv)
        _record(W, IS, REC, IS[I_ROW], t + dt, nv)
        IS[I_ROW] += 1
    if (IS[I_NEV] > EV.shape[0] - 2 * nv - 2 or IS[I_ROW] >= REC.shape[0]
            or k % YIELD_EVERY == 0):
        return REQ_FLUSH  # the driver empties the buffers (and may take a Ctrl-C)
    return -1


@njit
def advance(W, IS, BUF, vec, mat) -> int:
    """Run steps until a Pinocchio call is needed; return the request code.

    ``vec``/``mat`` carry the answer to the previous request: ``aba`` (the
    acceleration), ``computeMinverse`` (``mat``, upper triangle) with
    ``nonLinearEffects`` (``vec``), or the nominal model's gravity (``vec``).
    The friction and control laws are those whose addresses (:mod:`.laws`) are in
    ``IS[I_FRICTION_LAW:I_FRICTION_LAW + 2]`` and ``IS[I_CONTROL_LAW:I_CONTROL_LAW + 2]``.
    """
    friction_eval = friction_at(IS[I_FRICTION_LAW], IS[I_FRICTION_LAW + 1])
    control_eval = control_at(IS[I_CONTROL_LAW], IS[I_CONTROL_LAW + 1])
    nv = IS[I_NV]
    ev0, ref0 = IS[I_EV0], IS[I_REF0]
    REC = BUF[:ev0]
    EV = BUF[ev0:ev0 + IS[I_EVCAP], :3]
    REF = BUF[ref0:ref0 + IS[I_NREF], :2 * nv]
    nc, nf = IS[I_NC], IS[I_NF]
    S = W[R_PARAM + nc + nf:R_PARAM + nc + nf + 8 + 3 * nv, :nv]
    Z = IS[IS[I_SCRATCH]:IS[I_SCRATCH] + 10 * nv].reshape((10, nv))
    held = Z[9]
    zero = W[R_ZERO, :nv]
    Pc = W[R_PARAM:R_PARAM + nc]
    Pf = W[R_PARAM + nc:R_PARAM + nc + nf]
    dt = W[R_SCALARS, S_DT]
    q, v = W[R_Q, :nv], W[R_V, :nv]
    stage = IS[I_STAGE]
    while True:
        if stage == ST_PRE:
            if IS[I_K] >= IS[I_NSTEPS]:
                return REQ_DONE
            if REF.shape[0] > 1 and IS[I_K] + 1 - IS[I_REFK0] >= REF.shape[0]:
                return REQ_REF  # steps k and k + 1 must be in the reference block
            _ref(W, IS, REF, IS[I_K], nv)
            control_eval(Pc, q, v, W[R_QREF, :nv], W[R_VREF, :nv], W[R_U, :nv])
            friction_eval(Pf, q, v, W[R_SLIP, :nv], W[R_FSLIP, :nv], W[R_BOUND, :nv])
            if IS[I_GRAVITY] == G_NOMINAL:
                IS[I_STAGE] = ST_GNOM
                return REQ_GNOM
            for i in range(nv):
                W[R_TAU, i] = W[R_U, i]
            stage = _TORQUES  # torques ready
        elif stage == ST_GNOM:  # vec = the nominal model's G(q)
            for i in range(nv):
                W[R_TAU, i] = vec[i] + W[R_U, i]
            stage = _TORQUES
        if stage == _TORQUES:
            n_rest = 0
            for i in range(nv):
                W[R_TAU_IN, i] = W[R_TAU, i] + W[R_FSLIP, i]
                if v[i] == 0.0:
                    n_rest += 1
            if IS[I_SMOOTH]:
                IS[I_STAGE] = ST_ABA_SMOOTH
                return REQ_ABA
            if n_rest == 0:
                IS[I_STAGE] = ST_ABA
                return REQ_ABA
            if n_rest == nv and IS[I_GRAVITY] == G_CANCEL:
                # at rest on the gravity-free plant: nle = 0, holding needs no call
                if _hold_all(W, zero, nv):
                    stage = _FINISH
                else:
                    IS[I_SOLVES] += 1
                    IS[I_STAGE] = ST_MINV_REST
                    return REQ_MINV
            else:
                IS[I_STAGE] = ST_MINV_NLE
                return REQ_MINV_NLE
        elif stage == ST_ABA_SMOOTH:
            for i in range(nv):
                W[R_VNEXT, i] = v[i] + dt * vec[i]
                W[R_F, i] = W[R_FSLIP, i]
                W[R_HELD, i] = 0.0
            stage = _FINISH
        elif stage == ST_ABA:
            crossing = False
            for i in range(nv):
                W[R_VFREE, i] = v[i] + dt * vec[i]
                if W[R_VFREE, i] * (1.0 if v[i] > 0.0 else -1.0) <= 0.0:
                    crossing = True
            if not crossing:
                for i in range(nv):
                    W[R_VNEXT, i] = W[R_VFREE, i]
                    W[R_F, i] = W[R_FSLIP, i]
                    W[R_HELD, i] = 0.0
                stage = _FINISH
            else:
                IS[I_SOLVES] += 1
                IS[I_STAGE] = ST_MINV_BOX
                return REQ_MINV
        elif stage == ST_MINV_NLE or stage == ST_MINV_REST:
            symmetrize_upper(mat)
            all_rest = True
            for i in range(nv):
                s = 0.0
                for j in range(nv):
                    b = W[R_TAU_IN, j] - (vec[j] if stage == ST_MINV_NLE else 0.0)
                    s += mat[i, j] * b
                W[R_VFREE, i] = v[i] + dt * s
                if v[i] != 0.0:
                    all_rest = False
            if stage == ST_MINV_NLE and all_rest and _hold_all(W, vec, nv):
                stage = _FINISH
            else:
                if stage == ST_MINV_NLE:
                    IS[I_SOLVES] += 1
                stage = _BOX
        elif stage == ST_MINV_BOX:
            symmetrize_upper(mat)
            stage = _BOX
        if stage == _BOX:
            status = box_friction(mat, v, W[R_VFREE, :nv], W[R_FSLIP, :nv], W[R_SLIP, :nv],
                                  W[R_BOUND, :nv], dt, W[R_VNEXT, :nv], W[R_F, :nv], held,
                                  S, Z, W[R_HELD_PREV, :nv])
            if status != OK:
                IS[I_ERROR] = status
                return REQ_ERROR
            for i in range(nv):
                W[R_HELD, i] = 1.0 if held[i] else 0.0
            stage = _FINISH
        if stage == _FINISH:
            request = _finish(W, IS, REF, REC, EV, nv)
            stage = ST_PRE
            IS[I_STAGE] = ST_PRE
            if request >= 0:
                return request
