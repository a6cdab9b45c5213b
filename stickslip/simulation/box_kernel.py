"""The ``timestep`` method's friction solve, as a compiled kernel (one robot, one step).

The one box solve of every ``timestep`` loop (:mod:`.timestep`, :mod:`.timestep_kernel`),
written in the numba subset with preallocated outputs and status codes instead of
exceptions (plain Python without numba):

1. every joint at rest or whose free velocity ``v_free`` crosses zero is *boxed*;
2. the boxed joints get the friction in ``|f_i| <= tau_max_i`` that zeroes every
   velocity it can hold: the box-constrained problem ``w = W f + c``,
   ``W = dt M^-1`` (restricted to the boxed joints), solved exactly by block
   principal pivoting (Júdice & Pires, 1994), :func:`box_lcp`;
3. boxed joints that break away slide on with their slip friction: their box shrinks
   to ``min(tau_slip, tau_max)`` and the whole box is solved again, until no further
   joint breaks away;
4. a sliding joint carried across zero by the coupling through ``M^-1`` is boxed
   too and the solve repeated;
5. hard stops (``position_limits = "stop"``): a joint at a stop, or carried past one,
   gets the stop's one-sided impulse on the same row, so that the row's box has bounds
   ``[lo, hi]`` with an infinite side and a target velocity (:func:`_row`; the box
   solve :func:`box_mlcp` takes any ``lo <= hi``): still one exact solve for
   friction and stops together.

Held joints end the step with ``v = 0`` exactly; a joint on a stop with ``v`` that
lands it there exactly.
"""

from __future__ import annotations

import numpy as np

from ..robot.limits import within_stop
from .jit import njit, njit_inline

OK = 0
NOT_CONVERGED = 1
NOT_SPD = 2

MESSAGES = {
    NOT_CONVERGED: "box-constrained friction solve did not converge",
    NOT_SPD: "the inertia matrix is not positive definite at this state "
             "(check the URDF's masses and inertias)",
}


@njit_inline
def symmetrize_upper(A: np.ndarray) -> None:
    """Copy the upper triangle onto the lower one in place (Pinocchio fills the upper)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i):
            A[i, j] = A[j, i]


@njit_inline
def cholesky(A, L, n) -> bool:
    """``A[:n, :n] = L L^T`` into the lower triangle of ``L`` (``A`` symmetric; only its
    lower triangle is read); False if ``A`` is not positive definite."""
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return True


@njit_inline
def solve_spd(A, b, x, L, y) -> bool:
    """Solve ``A x = b`` by Cholesky (``A`` symmetric positive definite, n x n; ``L`` and
    ``y`` are work arrays of at least that size); False if ``A`` is not SPD."""
    n = b.shape[0]
    if n == 1:
        if not A[0, 0] > 0.0:
            return False
        x[0] = b[0] / A[0, 0]
        return True
    if not cholesky(A, L, n):
        return False
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return True


S_ROWS = 11  # the float work array S is (S_ROWS + 3 nv, nv): rows, then three nv blocks
Z_ROWS = 11  # the int64 work array Z is (Z_ROWS, nv)


@njit_inline
def _box_solution(W, c, lo, hi, state, f, w, S, Z) -> bool:
    """``f`` for a pivoting state (-1 at ``lo``, +1 at ``hi``, 0 free) and ``w = W f + c``."""
    n = c.shape[0]
    nv = S.shape[1]
    idx = Z[6]
    nfree = 0
    for i in range(n):
        f[i] = 0.0 if state[i] == 0 else (lo[i] if state[i] < 0 else hi[i])
        if state[i] == 0:
            idx[nfree] = i
            nfree += 1
    if nfree > 0:
        A = S[S_ROWS + nv:S_ROWS + nv + nfree, :nfree]
        rhs = S[5, :nfree]
        for a in range(nfree):
            i = idx[a]
            s = c[i]
            for j in range(n):
                if state[j] != 0:
                    s += W[i, j] * f[j]
            rhs[a] = -s
            for b in range(nfree):
                A[a, b] = W[i, idx[b]]
        x = S[6, :nfree]
        if not solve_spd(A, rhs, x, S[S_ROWS + 2 * nv:S_ROWS + 2 * nv + nfree, :nfree],
                         S[7, :nfree]):
            return False
        for a in range(nfree):
            f[idx[a]] = x[a]
    for i in range(n):
        s = c[i]
        for j in range(n):
            s += W[i, j] * f[j]
        w[i] = s
    return True


@njit_inline
def _box_lcp(W, c, lo, hi, f, w, held, S, Z, max_iter, guess) -> int:
    """Block principal pivoting from "every row at the bound ``c`` pushes it to", or free
    where ``guess`` says or that bound is infinite (the solution is unique, ``W`` being
    positive definite: the start changes only the number of pivots)."""
    n = c.shape[0]
    state, fixed, wrong = Z[3, :n], Z[4, :n], Z[5, :n]
    cmax = 0.0
    bmax = 0.0
    for i in range(n):
        fixed[i] = 1 if hi[i] <= lo[i] else 0
        state[i] = 0
        if guess[i] == 0:
            if c[i] > 0 and np.isfinite(lo[i]):
                state[i] = -1
            elif c[i] < 0 and np.isfinite(hi[i]):
                state[i] = 1
        if fixed[i]:
            state[i] = 1
        cmax = max(cmax, abs(c[i]))
        for b in (lo[i], hi[i]):
            if np.isfinite(b):
                bmax = max(bmax, abs(b))
    scale_w = 1e-12 * (1.0 + cmax)
    scale_f = 1e-12 * (1.0 + bmax)
    best = n + 1
    stalls = 0
    for _ in range(max_iter):
        if not _box_solution(W, c, lo, hi, state, f, w, S, Z):
            return NOT_SPD
        count = 0
        last = -1
        for i in range(n):
            free = state[i] == 0
            bad = (free and (f[i] > hi[i] + scale_f or f[i] < lo[i] - scale_f)) or (
                (not free) and fixed[i] == 0 and w[i] * state[i] > scale_w)
            wrong[i] = 1 if bad else 0
            if bad:
                count += 1
                last = i
        if count == 0:
            for i in range(n):
                held[i] = 1 if (state[i] == 0 and fixed[i] == 0) else 0
                if held[i]:
                    w[i] = 0.0
                f[i] = min(max(f[i], lo[i]), hi[i])
            return OK
        if count < best:
            best = count
            stalls = 0
        else:
            stalls += 1
            if stalls >= 3:
                for i in range(n):
                    wrong[i] = 1 if i == last else 0
        for i in range(n):
            if wrong[i]:
                if state[i] == 0:
                    state[i] = -1 if f[i] < lo[i] else 1
                else:
                    state[i] = 0
    return NOT_CONVERGED


@njit
def box_mlcp(W, c, lo, hi, f, w, held, max_iter=100) -> int:
    """The one box solve, with bounds ``lo <= f <= hi`` (``lo <= 0 <= hi`` or
    ``lo == hi``; either may be infinite): :func:`~.stiction.solve_box_lcp` (outputs in
    place).

    Finds ``f`` with ``lo_i <= f_i <= hi_i``, ``w = W f + c``, ``w_i = 0`` where
    ``lo_i < f_i < hi_i``, ``w_i >= 0`` where ``f_i = lo_i`` and ``w_i <= 0`` where
    ``f_i = hi_i``; sets ``w_i = 0`` exactly and ``held_i`` (bool) on the rows strictly
    inside their box.
    """
    n = c.shape[0]
    S = np.zeros((S_ROWS + 3 * n, max(n, 1)))
    Z = np.zeros((Z_ROWS, max(n, 1)), np.int64)
    status = _box_lcp(W, c, lo, hi, f, w, Z[2, :n], S, Z, max_iter, Z[8, :n])
    for i in range(n):
        held[i] = Z[2, i] != 0
    return status


@njit
def box_lcp(W, c, bound, f, w, held, max_iter=100) -> int:
    """:func:`box_mlcp` with the symmetric box ``|f_i| <= bound_i``: ``f_i = -bound_i
    sgn(w_i)`` where it is not held."""
    lo = np.empty(c.shape[0])
    for i in range(c.shape[0]):
        lo[i] = -bound[i]
    return box_mlcp(W, c, lo, bound, f, w, held, max_iter)


@njit_inline
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit_inline
def boxed(v_i: float, w_i: float) -> bool:
    """Joint ``i`` gets a friction box: it is at rest (``v_i = 0``), or its velocity
    ``w_i`` after the step (free, or with the boxed joints' friction) does not keep the
    sign of ``v_i`` (it reaches zero)."""
    return v_i == 0.0 or w_i * _sign(v_i) <= 0.0


_within_stop = njit_inline(within_stop)  # the rule of JointLimits.at_stop, compiled


@njit_inline
def stop_speeds(q_i, lower_i, upper_i, dt):
    """The velocity bounds of a joint's stops over a step ``vlo <= v_next <= vhi`` [rad/s]
    (``±inf`` where there is no stop), and whether it is at its lower / upper stop: within
    :data:`~stickslip.robot.limits.STOP_ULPS` of it (the rounding of the landing step
    ``q + dt (upper - q) / dt``), where the bound is 0."""
    at_lo = lower_i > -np.inf and _within_stop(q_i - lower_i, lower_i)
    at_hi = upper_i < np.inf and _within_stop(upper_i - q_i, upper_i)
    vlo = 0.0 if at_lo else (lower_i - q_i) / dt
    vhi = 0.0 if at_hi else (upper_i - q_i) / dt
    return vlo, vhi, at_lo, at_hi


@njit
def passes_stop(q, v_free, lower, upper, dt) -> bool:
    """True if a joint's free velocity would carry it past one of its stops this step."""
    for i in range(q.shape[0]):
        vlo, vhi, _, _ = stop_speeds(q[i], lower[i], upper[i], dt)
        if v_free[i] > vhi or v_free[i] < vlo:
            return True
    return False


@njit_inline
def _row(box_i, stop_i, at_stop, bound_i, level_i, vlo, vhi):
    """The box row of a joint: ``(lo, hi, target velocity, breaks away)``.

    A boxed joint alone: its friction box ``[-bound, bound]``, target 0. At its upper stop
    (lower: mirrored): friction and stop impulse on the same coordinate, ``[-inf, bound]``,
    target 0. Carried to its stop from a gap: the slip friction plus the stop impulse,
    ``[-inf, -level]``, target ``vhi`` (the step lands on the stop). A sliding joint (its
    slip friction already in ``c``) carried to its stop: the stop impulse ``[-inf, 0]``,
    target ``vhi``.
    """
    inf = np.inf
    if stop_i == 0:
        return -bound_i, bound_i, 0.0, True
    if box_i and at_stop:
        if stop_i > 0:
            return -inf, bound_i, 0.0, True
        return -bound_i, inf, 0.0, True
    if box_i:
        return (-inf, -level_i, vhi, False) if stop_i > 0 else (level_i, inf, vlo, False)
    return (-inf, 0.0, vhi, False) if stop_i > 0 else (0.0, inf, vlo, False)


@njit_inline
def break_away(held, limit, slip, bound, idx, can) -> bool:
    """Step 3: a boxed joint that ends at its bound (not ``held``) breaks away: its
    friction drops to the slip level, so its box ``limit`` shrinks to ``min(tau_slip,
    tau_max)`` (in place) and the whole box is solved again. ``held``, ``limit``: the
    boxed joints', (na,); ``slip``, ``bound``: every joint's, (nv,); ``idx``: the boxed
    joints' indices; ``can``: which boxed rows may break away (0 for a joint landing on a
    hard stop, :func:`_row`). True if a joint broke away (solve again)."""
    broke = False
    for a in range(limit.shape[0]):
        i = idx[a]
        level = min(slip[i], bound[i])
        if can[a] and not held[a] and limit[a] > level:
            limit[a] = level
            broke = True
    return broke


@njit_inline
def cross_zero(box, v, v_next, bound) -> bool:
    """Step 4: box (``box[i] = 1``, in place) every joint not boxed yet that ``v_next``
    carries across zero (:func:`boxed`; a joint with ``bound < 0``, smooth friction, has
    no box); True if there was one (solve again)."""
    crossed = False
    for i in range(v.shape[0]):
        if not box[i] and bound[i] >= 0.0 and boxed(v[i], v_next[i]):
            box[i] = 1
            crossed = True
    return crossed


@njit_inline
def _solve_boxed(Minv, q, v_free, f_slip, slip, bound, lower, upper, box, dt, v_next, f,
                 f_stop, held, S, Z, guess) -> int:
    """One pass of steps 2-3 for the boxed set ``box`` and the stops ``Z[9]``: friction,
    stop torque, new velocity, held mask."""
    nv = v_free.shape[0]
    c = S[0, :nv]
    active, idx, ha, stop = Z[0, :nv], Z[1, :nv], Z[2, :nv], Z[9, :nv]
    for i in range(nv):
        c[i] = v_free[i]
        f[i] = f_slip[i]
        f_stop[i] = 0.0
        held[i] = False
    for j in range(nv):
        if box[j]:
            for i in range(nv):
                c[i] -= dt * Minv[i, j] * f[j]
    for j in range(nv):
        if box[j]:
            f[j] = 0.0
    na = 0
    for i in range(nv):
        active[i] = 1 if (box[i] or stop[i] != 0) else 0
        if active[i]:
            idx[na] = i
            na += 1
    if na > 0:
        W = S[S_ROWS:S_ROWS + na, :na]
        ca, ba, fa, wa = S[1, :na], S[2, :na], S[3, :na], S[4, :na]
        lo, hi, tgt = S[8, :na], S[9, :na], S[10, :na]
        ga, can = Z[8, :na], Z[10, :na]
        for a in range(na):
            ba[a] = bound[idx[a]]
        while True:
            for a in range(na):
                i = idx[a]
                vlo, vhi, at_lo, at_hi = stop_speeds(q[i], lower[i], upper[i], dt)
                lo[a], hi[a], tgt[a], breaks = _row(box[i] != 0, stop[i], at_hi if stop[i] > 0
                                                    else at_lo, ba[a], min(slip[i], bound[i]),
                                                    vlo, vhi)
                can[a] = 1 if breaks else 0
                ca[a] = c[i] - tgt[a]
                ga[a] = 1 if guess[i] != 0.0 else 0
                for b in range(na):
                    W[a, b] = dt * Minv[i, idx[b]]
            status = _box_lcp(W, ca, lo, hi, fa, wa, ha[:na], S, Z, 100, ga)
            if status != OK:
                return status
            if not break_away(ha[:na], ba, slip, bound, idx, can):
                break
        for a in range(na):
            i = idx[a]
            total = fa[a]
            if not box[i]:  # a sliding joint's stop: its slip friction stays in c
                f[i], f_stop[i] = f_slip[i], total
            elif stop[i] == 0:
                f[i] = total
            else:  # at the stop: friction first, up to its bound, the stop takes the
                # rest (the split of a held joint is not unique); landing: slip friction
                friction = min(max(total, -ba[a]), ba[a])
                if tgt[a] != 0.0:
                    friction = hi[a] if stop[i] > 0 else lo[a]
                f[i], f_stop[i] = friction, total - friction
            fa[a] = total
            held[i] = ha[a] != 0 and box[i] != 0 and tgt[a] == 0.0
    for i in range(nv):
        s = c[i]
        for a in range(na):
            s += dt * Minv[i, idx[a]] * fa[a]
        v_next[i] = s
    for a in range(na):
        i = idx[a]
        if ha[a] != 0:  # inside its box: at its target velocity exactly
            v_next[i] = tgt[a]
    return OK


@njit_inline
def box_friction(Minv, q, v, v_free, f_slip, slip, bound, lower, upper, dt, v_next, f,
                 f_stop, held, S, Z, guess) -> int:
    """Friction of the joints at rest or crossing zero, the torque of the stops, and the
    step's new velocity.

    A joint's stops (``lower``, ``upper``: ``±inf`` where there is none) bound its new
    velocity by ``(lower - q) / dt <= v_next <= (upper - q) / dt`` with a one-sided
    impulse (inelastic: the joint lands on the stop and stays there while pushed into
    it). A joint that is, or would be carried, past a stop gets that row in the same box
    solve as the friction (:func:`_row`); on one coordinate the friction box and the
    stop make one box with an infinite side.

    Args:
        Minv: inverse inertia matrix, symmetric, (nv, nv).
        q: position at the start of the step, (nv,).
        v: velocity at the start of the step, (nv,).
        v_free: velocity after the step with slip friction on the moving joints, (nv,).
        f_slip: that slip friction (zero on joints at rest) [N·m], (nv,).
        slip: slip friction magnitude ``tau_slip(q, v)`` of every joint, (nv,).
        bound: breakaway bounds ``tau_max(q)``, (nv,); negative: the joint's friction is
            smooth (``f_slip`` whatever its velocity), it gets no friction box.
        lower, upper: the stops [rad or m] (``±inf``: none), (nv,).
        dt: step [s].
        v_next, f, f_stop, held: outputs: new velocity, friction over the step, the
            stops' torque (negative at an upper stop) [N·m], held mask (bool or 0/1; not
            a row of ``Z`` other than its last).
        S, Z: float work array ``(S_ROWS + 3 nv, nv)`` and int64 work array
            ``(Z_ROWS, nv)``.
        guess: joints likely held (nonzero), e.g. those held on the previous step: the
            pivoting starts from them (same solution, fewer pivots), (nv,).

    Returns:
        ``OK`` or an error code of :data:`MESSAGES`.
    """
    nv = v.shape[0]
    box, stop = Z[7, :nv], Z[9, :nv]
    for i in range(nv):
        box[i] = 1 if (bound[i] >= 0.0 and boxed(v[i], v_free[i])) else 0
        vlo, vhi, at_lo, at_hi = stop_speeds(q[i], lower[i], upper[i], dt)
        stop[i] = 0
        if (at_hi and (box[i] or v_free[i] > 0.0)) or (not box[i] and v_free[i] > vhi):
            stop[i] = 1
        elif (at_lo and (box[i] or v_free[i] < 0.0)) or (not box[i] and v_free[i] < vlo):
            stop[i] = -1
    for _ in range(4 * nv + 4):  # boxes are only added; a stop changes side rarely
        status = _solve_boxed(Minv, q, v_free, f_slip, slip, bound, lower, upper, box, dt,
                              v_next, f, f_stop, held, S, Z, guess)
        if status != OK:
            return status
        changed = cross_zero(box, v, v_next, bound)
        for i in range(nv):  # carried past a stop (also the other one, by the coupling)
            vlo, vhi, _, _ = stop_speeds(q[i], lower[i], upper[i], dt)
            if v_next[i] > vhi and stop[i] != 1:
                stop[i] = 1
                changed = True
            elif v_next[i] < vlo and stop[i] != -1:
                stop[i] = -1
                changed = True
        if not changed:
            return OK
    return NOT_CONVERGED
