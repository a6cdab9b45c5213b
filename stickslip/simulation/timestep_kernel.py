"""The compiled ``timestep`` loop over B copies (B = 1 for a single run).

:func:`advance` runs the steps of the ``timestep`` method (:mod:`.timestep`) for all
copies in lockstep until a Pinocchio quantity is needed, then returns a request code;
the driver (:mod:`.timestep_loop`) computes it (one call for a single run, a pool or a
compiled tree kernel for a batch), hands it back in ``vec``/``mat`` and calls again.
One step of one copy, with the rules of :mod:`.step_rules`:

1. the laws (the controller without ``G``, slip friction and breakaway bounds):
   compiled here, or, with ``I_LAWS = LAWS_GIVEN``, computed by the driver
   (``REQ_LAWS``); the nominal model's ``G`` is ``REQ_GNOM``;
2. a copy entirely at rest tries the hold-all rule: with ``G`` cancelled (the plant
   runs without gravity) at no cost, else with the plant's ``G`` (``REQ_GRAV``);
3. the others get ``v_free = v + dt aba(q, v, tau + f_slip)`` (``REQ_ABA``);
4. a copy at rest that the hold-all rule cannot hold, or with a joint at rest or
   crossing zero, gets ``M^-1`` (``REQ_MINV``) and the box solve;
5. events, divergence check, update and recording.

Steps on which every copy is held with ``G`` cancelled need no call at all and run
back to back inside the kernel.

All state lives in two flat arrays carved by offsets (few arguments: each array passed
from Python costs a fixed time per call): ``FB`` float64 and ``IB`` int64; the driver
builds them with :func:`layout`. ``vec`` is (B nv,) and ``mat`` (B nv, nv): copy ``c``'s
answer is ``vec[c nv:(c + 1) nv]`` (``aba``, or ``G``) and ``mat[c nv:(c + 1) nv]``
(``M^-1``, upper triangle at least).
"""

from __future__ import annotations

import numpy as np

from .box_kernel import OK, box_friction, symmetrize_upper
from .jit import njit
from .model_kernels import control_eval, friction_eval
from .step_rules import EV_NONE, EV_REVERSE, FINE, advance_state, diverged, hold_all, \
    needs_box, step_events

# rows of X (N_X, B, nv)
R_Q, R_V, R_U, R_TAU, R_SLIP, R_FSLIP, R_BOUND, R_TAU_IN, R_VFREE, R_VNEXT, R_F, R_HELD, \
    R_HELD_PREV, R_GHOLD, R_GNOM, R_QSTEP, R_QREF, R_VREF, R_TAU_LAST, R_F_LAST, \
    R_HELD_LAST, R_CODES, R_TIMES, R_CHECK = range(24)
N_X = 24
# rows of REC (N_REC, cap, B, nv); TREC (cap, 1 + 2 nv) holds t | q_ref | v_ref
REC_Q, REC_V, REC_TAU, REC_F, REC_STUCK, REC_QSTEP = range(6)
N_REC = 6
# rows of C (N_C, B), per copy
C_ALIVE, C_STATUS, C_STAGE, C_SOLVES, C_SAMPLES, C_EVENTS, C_FAILK = range(7)
N_C = 7
DIVERGED = 99  # C_STATUS of a copy whose step failed the divergence check
# IB: settings, counters, then offsets
I_B, I_NV, I_NSTEPS, I_EVERY, I_K, I_STAGE, I_ROW, I_NEV, I_FKIND, I_CKIND, I_GMODE, \
    I_LAWS, I_SET_VALUED, I_TORQUES, I_REFK0, I_NREF, I_RECCAP, I_EVCAP, I_ALIVE, I_NPC, \
    I_NPF, I_FLUSH_EVERY, O_X, O_PC, O_PF, O_REC, O_TREC, O_EV, O_REF, O_S, O_SCAL, O_C, \
    O_Z = range(33)
N_I = 33
G_CANCEL, G_NOMINAL, G_NONE = range(3)  # the controller's gravity term
LAWS_COMPILED, LAWS_GIVEN = range(2)
# per-copy stage of the current step
PS_DONE, PS_GRAV, PS_ABA, PS_MINV, PS_MINV_REST = range(5)
# global stages (where advance resumes)
S_START, S_LAWS, S_TORQUE, S_GRAV, S_ABA, S_MINV, S_FINISH = range(7)
REQ_DONE, REQ_LAWS, REQ_GNOM, REQ_GRAV, REQ_ABA, REQ_MINV, REQ_REF, REQ_FLUSH = range(8)
YIELD_EVERY = 1 << 16  # steps between flushes at most (a Ctrl-C is taken there)


def layout(B: int, nv: int, n_ctrl_rows: int, n_fric_rows: int, rec_cap: int, ev_cap: int,
           n_ref: int) -> tuple[np.ndarray, np.ndarray]:
    """Zeroed ``FB``, ``IB`` for B copies with the offsets and sizes filled in."""
    w = max(nv, 1)
    sizes = ((O_X, N_X * B * nv), (O_PC, B * n_ctrl_rows * nv), (O_PF, B * n_fric_rows * nv),
             (O_REC, N_REC * rec_cap * B * nv), (O_TREC, rec_cap * (1 + 2 * nv)),
             (O_EV, ev_cap * 4), (O_REF, n_ref * 2 * nv), (O_S, (8 + 3 * nv) * w), (O_SCAL, 2))
    IB = np.zeros(N_I + N_C * B + 9 * w, np.int64)
    end = 0
    for key, size in sizes:
        IB[key], end = end, end + size
    IB[O_C], IB[O_Z] = N_I, N_I + N_C * B
    IB[I_B], IB[I_NV], IB[I_RECCAP], IB[I_EVCAP], IB[I_NREF] = B, nv, rec_cap, ev_cap, n_ref
    IB[I_NPC], IB[I_NPF] = n_ctrl_rows, n_fric_rows
    return np.zeros(end), IB


@njit
def _laws(X, Pc, Pf, fkind, ckind, c) -> None:
    """The compiled laws of copy ``c``: the one place the loop calls them."""
    control_eval(ckind, Pc[c], X[R_Q, c], X[R_V, c], X[R_QREF, 0], X[R_VREF, 0], X[R_U, c])
    friction_eval(fkind, Pf[c], X[R_Q, c], X[R_V, c], X[R_SLIP, c], X[R_FSLIP, c],
                  X[R_BOUND, c])


@njit
def _decide(X, C, c, nv, gmode, set_valued) -> int:
    """The applied torque of copy ``c`` and what its step needs first (``PS_*``)."""
    n_rest = 0
    for i in range(nv):
        X[R_TAU, c, i] = X[R_U, c, i] + (X[R_GNOM, c, i] if gmode == G_NOMINAL else 0.0)
        X[R_TAU_IN, c, i] = X[R_TAU, c, i] + X[R_FSLIP, c, i]
        if X[R_V, c, i] == 0.0:
            n_rest += 1
    if not set_valued or n_rest < nv:
        return PS_ABA
    if gmode != G_CANCEL:
        return PS_GRAV
    for i in range(nv):  # at rest on the gravity-free plant: nle = 0
        X[R_GHOLD, c, i] = 0.0
    return _hold(X, C, c)


@njit
def _hold(X, C, c) -> int:
    if hold_all(X[R_GHOLD, c], X[R_TAU, c], X[R_BOUND, c], X[R_F, c], X[R_VNEXT, c],
                X[R_HELD, c]):
        return PS_DONE
    return PS_MINV_REST


@njit
def _free(X, c, nv, set_valued) -> int:
    """After ``aba``: the free step, or the box solve when a joint rests or crosses zero."""
    if set_valued and needs_box(X[R_V, c], X[R_VFREE, c]):
        return PS_MINV
    for i in range(nv):
        X[R_VNEXT, c, i] = X[R_VFREE, c, i]
        X[R_F, c, i] = X[R_FSLIP, c, i]
        X[R_HELD, c, i] = 0.0
    return PS_DONE


@njit
def _box(X, C, c, k, Minv, S, Z, dt, nv, rest) -> None:
    """The box solve of copy ``c`` (``rest``: ``v_free`` from ``M^-1`` and ``G``)."""
    symmetrize_upper(Minv)
    if rest:
        for i in range(nv):
            s = 0.0
            for j in range(nv):
                s += Minv[i, j] * (X[R_TAU_IN, c, j] - X[R_GHOLD, c, j])
            X[R_VFREE, c, i] = X[R_V, c, i] + dt * s
    C[C_SOLVES, c] += 1
    status = box_friction(Minv, X[R_V, c], X[R_VFREE, c], X[R_FSLIP, c], X[R_SLIP, c],
                          X[R_BOUND, c], dt, X[R_VNEXT, c], X[R_F, c], X[R_HELD, c], S, Z,
                          X[R_HELD_PREV, c])
    if status != OK:
        C[C_STATUS, c] = status
        C[C_ALIVE, c] = 0
        C[C_FAILK, c] = k


@njit
def _finish(X, C, EV, IB, c, k, dt, nv, vlim) -> None:
    """Events, divergence check and update of copy ``c`` at the end of step ``k``."""
    t = k * dt
    if k > 0:
        C[C_EVENTS, c] += step_events(X[R_HELD_PREV, c], X[R_HELD, c], X[R_V, c],
                                      X[R_VNEXT, c], t, dt, X[R_CODES, c], X[R_TIMES, c])
        for rev in range(2):  # held changes, then reversals, in joint order
            for i in range(nv):
                code = X[R_CODES, c, i]
                if code != EV_NONE and (code == EV_REVERSE) == (rev == 1):
                    n = IB[I_NEV]
                    EV[n, 0], EV[n, 1], EV[n, 2], EV[n, 3] = c, X[R_TIMES, c, i], i, code
                    IB[I_NEV] = n + 1
    for i in range(nv):
        X[R_HELD_PREV, c, i] = X[R_HELD, c, i]
    check = diverged(X[R_VNEXT, c], X[R_TAU, c], X[R_F, c], vlim)
    if check != FINE:
        X[R_CHECK, c, 0] = check
        C[C_STATUS, c] = DIVERGED
        C[C_ALIVE, c] = 0
        C[C_FAILK, c] = k
        return
    for i in range(nv):
        X[R_TAU_LAST, c, i] = X[R_TAU, c, i]
        X[R_F_LAST, c, i] = X[R_F, c, i]
        X[R_HELD_LAST, c, i] = X[R_HELD, c, i]
        X[R_QSTEP, c, i] = X[R_Q, c, i]
    advance_state(X[R_Q, c], X[R_V, c], X[R_VNEXT, c], dt)


@njit
def _record(X, C, REC, TREC, row, c, nv, torques, first) -> None:
    """Row ``row`` of copy ``c``: its state, the torques of the step that led there and
    the position they were computed at (NaN for a copy that stopped)."""
    alive = C[C_ALIVE, c] != 0
    for i in range(nv):
        REC[REC_Q, row, c, i] = X[R_Q, c, i] if alive else np.nan
        REC[REC_V, row, c, i] = X[R_V, c, i] if alive else np.nan
        held = X[R_HELD, c, i] != 0.0 and (not first or X[R_V, c, i] == 0.0)
        REC[REC_STUCK, row, c, i] = 1.0 if (alive and held) else 0.0
        REC[REC_TAU, row, c, i] = X[R_TAU, c, i] if (alive and torques) else np.nan
        REC[REC_F, row, c, i] = X[R_F, c, i] if (alive and torques) else np.nan
        q_step = X[R_Q, c, i] if first else X[R_QSTEP, c, i]
        REC[REC_QSTEP, row, c, i] = q_step if (alive and torques) else np.nan
    if alive:
        C[C_SAMPLES, c] += 1


@njit
def _ref(X, REF, IB, j, nv) -> None:
    """The reference at step ``j`` into copy 0's ``q_ref, v_ref`` rows (one row for a
    set-point, else row ``j - IB[I_REFK0]`` of the block the driver filled)."""
    row = min(j - IB[I_REFK0], REF.shape[0] - 1)
    for i in range(nv):
        X[R_QREF, 0, i] = REF[row, i]
        X[R_VREF, 0, i] = REF[row, nv + i]


@njit
def advance(FB, IB, vec, mat) -> int:
    """Run steps until the driver must compute something; return the request code."""
    B, nv = IB[I_B], IB[I_NV]
    w = max(nv, 1)
    cap, evcap, nref = IB[I_RECCAP], IB[I_EVCAP], IB[I_NREF]
    X = FB[IB[O_X]:IB[O_X] + N_X * B * nv].reshape((N_X, B, nv))
    Pc = FB[IB[O_PC]:IB[O_PC] + B * IB[I_NPC] * nv].reshape((B, IB[I_NPC], nv))
    Pf = FB[IB[O_PF]:IB[O_PF] + B * IB[I_NPF] * nv].reshape((B, IB[I_NPF], nv))
    REC = FB[IB[O_REC]:IB[O_REC] + N_REC * cap * B * nv].reshape((N_REC, cap, B, nv))
    TREC = FB[IB[O_TREC]:IB[O_TREC] + cap * (1 + 2 * nv)].reshape((cap, 1 + 2 * nv))
    EV = FB[IB[O_EV]:IB[O_EV] + evcap * 4].reshape((evcap, 4))
    REF = FB[IB[O_REF]:IB[O_REF] + nref * 2 * nv].reshape((nref, 2 * nv))
    S = FB[IB[O_S]:IB[O_S] + (8 + 3 * nv) * w].reshape((8 + 3 * nv, w))
    C = IB[IB[O_C]:IB[O_C] + N_C * B].reshape((N_C, B))
    Z = IB[IB[O_Z]:IB[O_Z] + 9 * w].reshape((9, w))
    dt, vlim = FB[IB[O_SCAL]], FB[IB[O_SCAL] + 1]
    gmode, set_valued = IB[I_GMODE], IB[I_SET_VALUED] != 0
    stage = IB[I_STAGE]
    while True:
        k = IB[I_K]
        if stage == S_START:
            if k >= IB[I_NSTEPS] or IB[I_ALIVE] == 0:
                return REQ_DONE
            if nref > 1 and k + 1 - IB[I_REFK0] >= nref:
                return REQ_REF  # steps k and k + 1 must be in the reference block
            _ref(X, REF, IB, k, nv)
            IB[I_STAGE] = S_LAWS
            if IB[I_LAWS] == LAWS_GIVEN:
                return REQ_LAWS
            for c in range(B):
                if C[C_ALIVE, c]:
                    _laws(X, Pc, Pf, IB[I_FKIND], IB[I_CKIND], c)
            stage = S_LAWS
        if stage == S_LAWS:
            IB[I_STAGE] = stage = S_TORQUE
            if gmode == G_NOMINAL:
                return REQ_GNOM
        if stage == S_TORQUE:
            wanted = 0
            for c in range(B):
                if C[C_ALIVE, c]:
                    if gmode == G_NOMINAL:
                        for i in range(nv):
                            X[R_GNOM, c, i] = vec[c * nv + i]
                    C[C_STAGE, c] = _decide(X, C, c, nv, gmode, set_valued)
                    if C[C_STAGE, c] == PS_GRAV:
                        wanted += 1
            IB[I_STAGE] = stage = S_GRAV
            if wanted:
                return REQ_GRAV
        if stage == S_GRAV:
            wanted = 0
            for c in range(B):
                if C[C_ALIVE, c]:
                    if C[C_STAGE, c] == PS_GRAV:
                        for i in range(nv):
                            X[R_GHOLD, c, i] = vec[c * nv + i]
                        C[C_STAGE, c] = _hold(X, C, c)
                    if C[C_STAGE, c] == PS_ABA:
                        wanted += 1
            IB[I_STAGE] = stage = S_ABA
            if wanted:
                return REQ_ABA
        if stage == S_ABA:
            wanted = 0
            for c in range(B):
                if C[C_ALIVE, c]:
                    if C[C_STAGE, c] == PS_ABA:
                        for i in range(nv):
                            X[R_VFREE, c, i] = X[R_V, c, i] + dt * vec[c * nv + i]
                        C[C_STAGE, c] = _free(X, c, nv, set_valued)
                    if C[C_STAGE, c] >= PS_MINV:
                        wanted += 1
            IB[I_STAGE] = stage = S_MINV
            if wanted:
                return REQ_MINV
        if stage == S_MINV:
            for c in range(B):
                if C[C_ALIVE, c] and C[C_STAGE, c] >= PS_MINV:
                    _box(X, C, c, k, mat[c * nv:(c + 1) * nv], S, Z, dt, nv,
                         C[C_STAGE, c] == PS_MINV_REST)
                    if not C[C_ALIVE, c]:
                        IB[I_ALIVE] -= 1
            stage = S_FINISH
        if stage == S_FINISH:
            row = IB[I_ROW]
            if k == 0:
                for c in range(B):
                    if C[C_ALIVE, c]:
                        _record(X, C, REC, TREC, row, c, nv, IB[I_TORQUES] != 0, True)
                _time_row(X, TREC, row, 0.0, nv)
                row += 1
            for c in range(B):
                if C[C_ALIVE, c]:
                    _finish(X, C, EV, IB, c, k, dt, nv, vlim)
                    if not C[C_ALIVE, c]:
                        IB[I_ALIVE] -= 1
            k += 1
            IB[I_K] = k
            if k % IB[I_EVERY] == 0 or k == IB[I_NSTEPS]:
                _ref(X, REF, IB, k, nv)
                for c in range(B):
                    _record(X, C, REC, TREC, row, c, nv, IB[I_TORQUES] != 0, False)
                _time_row(X, TREC, row, (k - 1) * dt + dt, nv)  # t + dt, as every loop
                row += 1
            IB[I_ROW] = row
            IB[I_STAGE] = stage = S_START
            if row + 1 >= cap or IB[I_NEV] > evcap - B * nv or k % IB[I_FLUSH_EVERY] == 0:
                return REQ_FLUSH  # the driver empties the buffers (and may take a Ctrl-C)


@njit
def _time_row(X, TREC, row, t, nv) -> None:
    TREC[row, 0] = t
    for i in range(nv):
        TREC[row, 1 + i] = X[R_QREF, 0, i]
        TREC[row, 1 + nv + i] = X[R_VREF, 0, i]
