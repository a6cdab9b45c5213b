"""The compiled ``timestep`` loop over B copies (B = 1 for a single run).

:func:`advance` runs the steps of the ``timestep`` method (:mod:`.timestep`) for all
copies in lockstep until a Pinocchio quantity is needed, then returns a request code;
the driver (:mod:`.timestep_loop`) computes it (one call for a single run, a pool or a
compiled tree kernel for a batch), hands it back in ``vec``/``mat`` and calls again.
One step of one copy, with the rules of :mod:`.step_rules`:

1. the laws (the controller without ``G``, slip friction and breakaway bounds):
   compiled here, or, with ``I_LAWS = LAWS_GIVEN``, computed by the driver
   (``REQ_LAWS``); the nominal model's ``G`` is ``REQ_GNOM``;
2. what the step needs is then known from the state alone, and asked for in one
   request (``REQ_CALLS`` plus the bits ``NEED_ABA``, ``NEED_NLE``, ``NEED_MINV``): a
   copy that moves needs ``aba`` (for ``v_free = v + dt aba(q, v, tau + f_slip)``); one
   partly at rest needs the box solve, so ``M^-1`` and ``nle`` (a single run) or ``aba``
   (a batch, which has ``aba`` of every copy at once anyway); one entirely at rest
   tries the hold-all rule, with ``G`` cancelled (the plant runs without gravity) at no
   cost, else with the plant's ``nle = G`` (``NEED_NLE``);
3. a copy whose free step crosses zero, or that the hold-all rule cannot hold, asks for
   ``M^-1`` in a second request; then the box solve;
4. events, divergence check, update and recording.

All state lives in two arrays (few arguments: each array passed from Python costs a
fixed time per call, and so does each reshape, so the kernel only slices rows): ``F``
float64, rows of width ``w = max(nv, 4)``, and ``IB`` int64, settings, counters and
offsets (``O_*``: first rows of each block in ``F``); :func:`layout` builds them. Row
blocks of ``F``: ``X`` (copy ``c``'s quantity ``R_*`` is row ``c N_X + R_*``), the laws'
parameters (``c n_rows + r``), the recorded samples (``(row B + c) N_REC + REC_*``), their
times and reference (``3 row + 0/1/2``: ``t`` in column 0, ``q_ref``, ``v_ref``), the
events (``copy, t, joint, kind``), the reference block (``2 j``: ``q_ref``, ``2 j + 1``:
``v_ref``), the box solve's work rows; per-copy counters are ``IB[O_C + c N_C + C_*]``. The answers: ``acc`` (B nv,), ``nle`` (B nv,) and ``mat``
(B nv, nv): copy ``c``'s are ``acc[c nv:(c + 1) nv]`` (``aba``), ``nle[...]`` (``nle``,
or ``G``: the nominal model's on ``REQ_GNOM``) and ``mat[c nv:(c + 1) nv]`` (``M^-1``,
upper triangle at least).
"""

from __future__ import annotations

import numpy as np

from .box_kernel import OK, box_friction, symmetrize_upper
from .jit import njit, njit_inline
from .model_kernels import control_eval, friction_eval
from .step_rules import EV_NONE, EV_REVERSE, FINE, advance_state, diverged, hold_all, \
    needs_box, step_events

# rows of X, per copy
R_Q, R_V, R_U, R_TAU, R_SLIP, R_FSLIP, R_BOUND, R_TAU_IN, R_VFREE, R_VNEXT, R_F, R_HELD, \
    R_HELD_PREV, R_GHOLD, R_GNOM, R_QSTEP, R_QREF, R_VREF, R_TAU_LAST, R_F_LAST, \
    R_HELD_LAST, R_CODES, R_TIMES, R_CHECK = range(24)
N_X = 24
# recorded quantities, per copy and sample
REC_Q, REC_V, REC_TAU, REC_F, REC_STUCK, REC_QSTEP = range(6)
N_REC = 6
# per-copy counters
C_ALIVE, C_STATUS, C_STAGE, C_SOLVES, C_SAMPLES, C_EVENTS, C_FAILK = range(7)
N_C = 7
DIVERGED = 99  # C_STATUS of a copy whose step failed the divergence check
# IB: settings, counters, then offsets
I_B, I_NV, I_NSTEPS, I_EVERY, I_K, I_STAGE, I_ROW, I_NEV, I_FKIND, I_CKIND, I_GMODE, \
    I_LAWS, I_SET_VALUED, I_TORQUES, I_REFK0, I_NREF, I_RECCAP, I_EVCAP, I_ALIVE, I_NPC, \
    I_NPF, I_FLUSH_EVERY, I_DIRECT, O_X, O_PC, O_PF, O_REC, O_TREC, O_EV, O_REF, O_S, \
    O_SCAL, O_C, O_Z = range(34)
N_I = 34
G_CANCEL, G_NOMINAL, G_NONE = range(3)  # the controller's gravity term
LAWS_COMPILED, LAWS_GIVEN = range(2)
# per-copy stage of the current step
# PS_ABA: moving; PS_NLE: at rest, for the hold-all rule; PS_MINV_NLE (single run) and
# PS_ABA_MINV (batch): partly at rest; PS_MINV_REST: at rest and not held by the hold-all
# rule; PS_MINV: crossing zero; PS_BOX (v_free known) and PS_BOX_MINV (v_free from M^-1
# and nle): M^-1 is in, solve the box
PS_DONE, PS_ABA, PS_NLE, PS_MINV_NLE, PS_ABA_MINV, PS_MINV_REST, PS_MINV, PS_BOX, \
    PS_BOX_MINV = range(9)
NEED_ABA, NEED_NLE, NEED_MINV = 1, 2, 4
NEEDS = (0, NEED_ABA, NEED_NLE, NEED_MINV | NEED_NLE, NEED_ABA | NEED_MINV, NEED_MINV,
         NEED_MINV, 0, 0)  # what each PS_* waits for
# global stages (where advance resumes)
S_START, S_LAWS, S_TORQUE, S_FIRST, S_SECOND, S_FINISH = range(6)
REQ_DONE, REQ_LAWS, REQ_GNOM, REQ_REF, REQ_FLUSH = range(5)
REQ_CALLS = 16  # + the NEED_* bits: compute those for the copies that need them
YIELD_EVERY = 1 << 16  # steps between flushes at most (a Ctrl-C is taken there)


def width(nv: int) -> int:
    """The row width of ``F``."""
    return max(nv, 4)


def layout(B: int, nv: int, n_ctrl_rows: int, n_fric_rows: int, rec_cap: int, ev_cap: int,
           n_ref: int) -> tuple[np.ndarray, np.ndarray]:
    """Zeroed ``F``, ``IB`` for B copies with the offsets and sizes filled in."""
    w = width(nv)
    rows = ((O_X, N_X * B), (O_PC, B * n_ctrl_rows), (O_PF, B * n_fric_rows),
            (O_REC, N_REC * rec_cap * B), (O_TREC, 3 * rec_cap), (O_EV, ev_cap),
            (O_REF, 2 * n_ref), (O_S, 8 + 3 * w), (O_SCAL, 1))
    IB = np.zeros(N_I + N_C * B + 9 * w, np.int64)
    end = 0
    for key, size in rows:
        IB[key], end = end, end + size
    IB[O_C], IB[O_Z] = N_I, N_I + N_C * B
    IB[I_B], IB[I_NV], IB[I_RECCAP], IB[I_EVCAP], IB[I_NREF] = B, nv, rec_cap, ev_cap, n_ref
    IB[I_NPC], IB[I_NPF] = n_ctrl_rows, n_fric_rows
    return np.zeros((end, w)), IB


@njit_inline
def _laws(X, P, IB, c, nv) -> None:
    """The compiled laws of copy ``c``: the one place the loop calls them."""
    o, npc, npf = c * N_X, IB[I_NPC], IB[I_NPF]
    Pc = P[IB[O_PC] + c * npc:IB[O_PC] + (c + 1) * npc, :nv]
    Pf = P[IB[O_PF] + c * npf:IB[O_PF] + (c + 1) * npf, :nv]
    control_eval(IB[I_CKIND], Pc, X[o + R_Q, :nv], X[o + R_V, :nv], X[R_QREF, :nv],
                 X[R_VREF, :nv], X[o + R_U, :nv])
    friction_eval(IB[I_FKIND], Pf, X[o + R_Q, :nv], X[o + R_V, :nv], X[o + R_SLIP, :nv],
                  X[o + R_FSLIP, :nv], X[o + R_BOUND, :nv])


@njit_inline
def _decide(X, c, nv, gmode, set_valued, direct) -> int:
    """The applied torque of copy ``c`` and what its step needs (``PS_*``)."""
    o = c * N_X
    n_rest = 0
    for i in range(nv):
        X[o + R_TAU, i] = X[o + R_U, i] + (X[o + R_GNOM, i] if gmode == G_NOMINAL else 0.0)
        X[o + R_TAU_IN, i] = X[o + R_TAU, i] + X[o + R_FSLIP, i]
        if X[o + R_V, i] == 0.0:
            n_rest += 1
    if not set_valued or n_rest == 0:
        return PS_ABA
    if n_rest < nv:
        return PS_MINV_NLE if direct else PS_ABA_MINV
    if gmode != G_CANCEL:
        return PS_NLE
    for i in range(nv):  # at rest on the gravity-free plant: nle = 0
        X[o + R_GHOLD, i] = 0.0
    return _hold(X, c, nv)


@njit_inline
def _hold(X, c, nv) -> int:
    o = c * N_X
    if hold_all(X[o + R_GHOLD, :nv], X[o + R_TAU, :nv], X[o + R_BOUND, :nv], X[o + R_F, :nv],
                X[o + R_VNEXT, :nv], X[o + R_HELD, :nv]):
        return PS_DONE
    return PS_MINV_REST


@njit_inline
def _free(X, c, nv, set_valued, acc, dt) -> int:
    """After ``aba``: the free step, or the box solve when a joint rests or crosses zero."""
    o = c * N_X
    for i in range(nv):
        X[o + R_VFREE, i] = X[o + R_V, i] + dt * acc[c * nv + i]
    if set_valued and needs_box(X[o + R_V, :nv], X[o + R_VFREE, :nv]):
        return PS_MINV
    for i in range(nv):
        X[o + R_VNEXT, i] = X[o + R_VFREE, i]
        X[o + R_F, i] = X[o + R_FSLIP, i]
        X[o + R_HELD, i] = 0.0
    return PS_DONE


@njit_inline
def _first(X, ps, c, nv, set_valued, acc, nle, dt) -> int:
    """Copy ``c`` after the first request: its free step or hold, or what its box needs."""
    if ps == PS_ABA:
        return _free(X, c, nv, set_valued, acc, dt)
    if ps == PS_ABA_MINV:
        _free(X, c, nv, set_valued, acc, dt)  # a joint is at rest: the box follows
        return PS_BOX
    if ps == PS_NLE or ps == PS_MINV_NLE:
        for i in range(nv):
            X[c * N_X + R_GHOLD, i] = nle[c * nv + i]
        return _hold(X, c, nv) if ps == PS_NLE else PS_BOX_MINV
    if ps == PS_MINV_REST:  # (from _decide: M^-1 came with the first request)
        return PS_BOX_MINV
    return ps


@njit_inline
def _box(X, C, c, k, Minv, S, Z, dt, nv, from_minv) -> None:
    """The box solve of copy ``c`` (``from_minv``: first ``v_free = v + dt M^-1 (tau +
    f_slip - nle)``, with ``nle`` in the ``R_GHOLD`` row)."""
    o = c * N_X
    symmetrize_upper(Minv)
    if from_minv:
        for i in range(nv):
            s = 0.0
            for j in range(nv):
                s += Minv[i, j] * (X[o + R_TAU_IN, j] - X[o + R_GHOLD, j])
            X[o + R_VFREE, i] = X[o + R_V, i] + dt * s
    C[c * N_C + C_SOLVES] += 1
    status = box_friction(Minv, X[o + R_V, :nv], X[o + R_VFREE, :nv], X[o + R_FSLIP, :nv],
                          X[o + R_SLIP, :nv], X[o + R_BOUND, :nv], dt, X[o + R_VNEXT, :nv],
                          X[o + R_F, :nv], X[o + R_HELD, :nv], S, Z, X[o + R_HELD_PREV, :nv])
    if status != OK:
        C[c * N_C + C_STATUS] = status
        C[c * N_C + C_ALIVE] = 0
        C[c * N_C + C_FAILK] = k


@njit_inline
def _finish(X, C, EV, IB, c, k, dt, nv, vlim) -> None:
    """Events, divergence check and update of copy ``c`` at the end of step ``k``."""
    o = c * N_X
    t = k * dt
    if k > 0:
        C[c * N_C + C_EVENTS] += step_events(
            X[o + R_HELD_PREV, :nv], X[o + R_HELD, :nv], X[o + R_V, :nv], X[o + R_VNEXT, :nv],
            t, dt, X[o + R_CODES, :nv], X[o + R_TIMES, :nv])
        for rev in range(2):  # held changes, then reversals, in joint order
            for i in range(nv):
                code = X[o + R_CODES, i]
                if code != EV_NONE and (code == EV_REVERSE) == (rev == 1):
                    n = IB[I_NEV]
                    EV[n, 0], EV[n, 1], EV[n, 2], EV[n, 3] = c, X[o + R_TIMES, i], i, code
                    IB[I_NEV] = n + 1
    for i in range(nv):
        X[o + R_HELD_PREV, i] = X[o + R_HELD, i]
    check = diverged(X[o + R_VNEXT, :nv], X[o + R_TAU, :nv], X[o + R_F, :nv], vlim)
    if check != FINE:
        X[o + R_CHECK, 0] = check
        C[c * N_C + C_STATUS] = DIVERGED
        C[c * N_C + C_ALIVE] = 0
        C[c * N_C + C_FAILK] = k
        return
    for i in range(nv):
        X[o + R_TAU_LAST, i] = X[o + R_TAU, i]
        X[o + R_F_LAST, i] = X[o + R_F, i]
        X[o + R_HELD_LAST, i] = X[o + R_HELD, i]
        X[o + R_QSTEP, i] = X[o + R_Q, i]
    advance_state(X[o + R_Q, :nv], X[o + R_V, :nv], X[o + R_VNEXT, :nv], dt)


@njit_inline
def _record(X, C, REC, row, c, B, nv, torques, first) -> None:
    """Row ``row`` of copy ``c``: its state, the torques of the step that led there and
    the position they were computed at (NaN for a copy that stopped)."""
    o, r = c * N_X, (row * B + c) * N_REC
    alive = C[c * N_C + C_ALIVE] != 0
    for i in range(nv):
        REC[r + REC_Q, i] = X[o + R_Q, i] if alive else np.nan
        REC[r + REC_V, i] = X[o + R_V, i] if alive else np.nan
        held = X[o + R_HELD, i] != 0.0 and (not first or X[o + R_V, i] == 0.0)
        REC[r + REC_STUCK, i] = 1.0 if (alive and held) else 0.0
        REC[r + REC_TAU, i] = X[o + R_TAU, i] if (alive and torques) else np.nan
        REC[r + REC_F, i] = X[o + R_F, i] if (alive and torques) else np.nan
        q_step = X[o + R_Q, i] if first else X[o + R_QSTEP, i]
        REC[r + REC_QSTEP, i] = q_step if (alive and torques) else np.nan
    if alive:
        C[c * N_C + C_SAMPLES] += 1


@njit_inline
def _ref(X, REF, IB, j, nv) -> None:
    """The reference at step ``j`` into copy 0's ``q_ref, v_ref`` rows (one row pair for a
    set-point, else pair ``j - IB[I_REFK0]`` of the block the driver filled)."""
    r = 2 * min(j - IB[I_REFK0], IB[I_NREF] - 1)
    for i in range(nv):
        X[R_QREF, i] = REF[r, i]
        X[R_VREF, i] = REF[r + 1, i]


@njit_inline
def _time_row(X, TREC, row, t, nv) -> None:
    TREC[3 * row, 0] = t
    for i in range(nv):
        TREC[3 * row + 1, i] = X[R_QREF, i]
        TREC[3 * row + 2, i] = X[R_VREF, i]


@njit
def advance(F, IB, acc, nle, mat) -> int:
    """Run steps until the driver must compute something; return the request code."""
    B, nv = IB[I_B], IB[I_NV]
    X = F[IB[O_X]:IB[O_X] + N_X * B]
    REF = F[IB[O_REF]:IB[O_REF] + 2 * IB[I_NREF]]
    C = IB[IB[O_C]:IB[O_C] + N_C * B]
    dt = F[IB[O_SCAL], 0]
    gmode, set_valued = IB[I_GMODE], IB[I_SET_VALUED] != 0
    stage = IB[I_STAGE]
    while True:
        if stage == S_START:
            k = IB[I_K]
            if k >= IB[I_NSTEPS] or IB[I_ALIVE] == 0:
                return REQ_DONE
            if IB[I_NREF] > 1 and k + 1 - IB[I_REFK0] >= IB[I_NREF]:
                return REQ_REF  # steps k and k + 1 must be in the reference block
            _ref(X, REF, IB, k, nv)
            IB[I_STAGE] = stage = S_LAWS
            if IB[I_LAWS] == LAWS_GIVEN:
                return REQ_LAWS
            for c in range(B):
                if C[c * N_C + C_ALIVE]:
                    _laws(X, F, IB, c, nv)
        if stage == S_LAWS:
            IB[I_STAGE] = stage = S_TORQUE
            if gmode == G_NOMINAL:
                return REQ_GNOM
        if stage == S_TORQUE:
            if gmode == G_NOMINAL:
                for c in range(B):
                    for i in range(nv):
                        X[c * N_X + R_GNOM, i] = nle[c * nv + i]
            need = 0
            for c in range(B):
                if C[c * N_C + C_ALIVE]:
                    ps = _decide(X, c, nv, gmode, set_valued, IB[I_DIRECT] != 0)
                    C[c * N_C + C_STAGE] = ps
                    need |= NEEDS[ps]
            IB[I_STAGE] = stage = S_FIRST
            if need:
                return REQ_CALLS + need
        if stage == S_FIRST:  # the first answers are in: resolve what they allow
            need = 0
            for c in range(B):
                if C[c * N_C + C_ALIVE]:
                    ps = _first(X, C[c * N_C + C_STAGE], c, nv, set_valued, acc, nle, dt)
                    C[c * N_C + C_STAGE] = ps
                    need |= NEEDS[ps]
            IB[I_STAGE] = stage = S_SECOND
            if need:
                return REQ_CALLS + need  # M^-1 of the copies that turned out to need it
        if stage == S_SECOND:
            for c in range(B):
                ps = C[c * N_C + C_STAGE]
                if C[c * N_C + C_ALIVE] and ps != PS_DONE:
                    w = F.shape[1]
                    _box(X, C, c, IB[I_K], mat[c * nv:(c + 1) * nv],
                         F[IB[O_S]:IB[O_S] + 8 + 3 * w],
                         IB[IB[O_Z]:IB[O_Z] + 9 * w].reshape((9, w)), dt, nv,
                         ps == PS_MINV_REST or ps == PS_BOX_MINV)
                    C[c * N_C + C_STAGE] = PS_DONE
                    if not C[c * N_C + C_ALIVE]:
                        IB[I_ALIVE] -= 1
            stage = S_FINISH
        if stage == S_FINISH:
            IB[I_STAGE] = stage = S_START
            if _finish_step(F, IB, X, C, B, nv, dt):
                return REQ_FLUSH  # the driver empties the buffers (and may take a Ctrl-C)


@njit_inline
def _finish_step(F, IB, X, C, B, nv, dt) -> bool:
    """End of step ``k`` for every copy: events, divergence, update, recording. True if
    the buffers must be flushed."""
    cap, evcap = IB[I_RECCAP], IB[I_EVCAP]
    REC = F[IB[O_REC]:IB[O_REC] + N_REC * cap * B]
    TREC = F[IB[O_TREC]:IB[O_TREC] + 3 * cap]
    EV = F[IB[O_EV]:IB[O_EV] + evcap]
    REF = F[IB[O_REF]:IB[O_REF] + 2 * IB[I_NREF]]
    vlim = F[IB[O_SCAL], 1]
    torques = IB[I_TORQUES] != 0
    k, row = IB[I_K], IB[I_ROW]
    if k == 0:
        for c in range(B):
            if C[c * N_C + C_ALIVE]:
                _record(X, C, REC, row, c, B, nv, torques, True)
        _time_row(X, TREC, row, 0.0, nv)
        row += 1
    for c in range(B):
        if C[c * N_C + C_ALIVE]:
            _finish(X, C, EV, IB, c, k, dt, nv, vlim)
            if not C[c * N_C + C_ALIVE]:
                IB[I_ALIVE] -= 1
    IB[I_K] = k + 1
    if (k + 1) % IB[I_EVERY] == 0 or k + 1 == IB[I_NSTEPS]:
        _ref(X, REF, IB, k + 1, nv)
        for c in range(B):
            _record(X, C, REC, row, c, B, nv, torques, False)
        _time_row(X, TREC, row, k * dt + dt, nv)  # t + dt, as every loop
        row += 1
    IB[I_ROW] = row
    return row + 1 >= cap or IB[I_NEV] > evcap - B * nv or (k + 1) % IB[I_FLUSH_EVERY] == 0
