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
   too and the solve repeated.

Held joints end the step with ``v = 0`` exactly.
"""

from __future__ import annotations

import numpy as np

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


@njit_inline
def _box_solution(W, c, bound, state, f, w, S, Z) -> bool:
    """``f`` for a pivoting state (-1/+1 at a bound, 0 free) and ``w = W f + c``."""
    n = c.shape[0]
    nv = S.shape[1]
    idx = Z[6]
    nfree = 0
    for i in range(n):
        f[i] = 0.0 if state[i] == 0 else state[i] * bound[i]
        if state[i] == 0:
            idx[nfree] = i
            nfree += 1
    if nfree > 0:
        A = S[8 + nv:8 + nv + nfree, :nfree]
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
        if not solve_spd(A, rhs, x, S[8 + 2 * nv:8 + 2 * nv + nfree, :nfree], S[7, :nfree]):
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
def _box_lcp(W, c, bound, f, w, held, S, Z, max_iter, guess) -> int:
    """Block principal pivoting from "every joint slides", or held where ``guess`` says
    (the solution is unique, ``W`` being positive definite: the start changes only the
    number of pivots)."""
    n = c.shape[0]
    state, fixed, wrong = Z[3, :n], Z[4, :n], Z[5, :n]
    cmax = 0.0
    bmax = 0.0
    for i in range(n):
        fixed[i] = 1 if bound[i] <= 0.0 else 0
        state[i] = 0 if guess[i] != 0 else (-1 if c[i] > 0 else (1 if c[i] < 0 else 0))
        if fixed[i]:
            state[i] = 1
        cmax = max(cmax, abs(c[i]))
        bmax = max(bmax, bound[i])
    scale_w = 1e-12 * (1.0 + cmax)
    scale_f = 1e-12 * (1.0 + bmax)
    best = n + 1
    stalls = 0
    for _ in range(max_iter):
        if not _box_solution(W, c, bound, state, f, w, S, Z):
            return NOT_SPD
        count = 0
        last = -1
        for i in range(n):
            free = state[i] == 0
            bad = (free and abs(f[i]) > bound[i] + scale_f) or (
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
                f[i] = min(max(f[i], -bound[i]), bound[i])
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
                    state[i] = -1 if f[i] < 0 else 1
                else:
                    state[i] = 0
    return NOT_CONVERGED


@njit
def box_lcp(W, c, bound, f, w, held, max_iter=100) -> int:
    """Exact box-constrained solve, :func:`~.stiction.solve_box_lcp` (outputs in place).

    Finds ``f`` with ``|f_i| <= bound_i``, ``w = W f + c``, ``w_i = 0`` where
    ``|f_i| < bound_i`` and ``f_i = -bound_i sgn(w_i)`` elsewhere; sets ``w_i = 0``
    exactly and ``held_i`` (bool) on the joints held inside their box.
    """
    n = c.shape[0]
    S = np.zeros((8 + 3 * n, max(n, 1)))
    Z = np.zeros((9, max(n, 1)), np.int64)
    status = _box_lcp(W, c, bound, f, w, Z[2, :n], S, Z, max_iter, Z[8, :n])
    for i in range(n):
        held[i] = Z[2, i] != 0
    return status


@njit_inline
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit_inline
def boxed(v_i: float, w_i: float) -> bool:
    """Joint ``i`` gets a friction box: it is at rest (``v_i = 0``), or its velocity
    ``w_i`` after the step (free, or with the boxed joints' friction) does not keep the
    sign of ``v_i`` (it reaches zero)."""
    return v_i == 0.0 or w_i * _sign(v_i) <= 0.0


@njit_inline
def break_away(held, limit, slip, bound, idx) -> bool:
    """Step 3: a boxed joint that ends at its bound (not ``held``) breaks away: its
    friction drops to the slip level, so its box ``limit`` shrinks to ``min(tau_slip,
    tau_max)`` (in place) and the whole box is solved again. ``held``, ``limit``: the
    boxed joints', (na,); ``slip``, ``bound``: every joint's, (nv,); ``idx``: the boxed
    joints' indices. True if a joint broke away (solve again)."""
    broke = False
    for a in range(limit.shape[0]):
        i = idx[a]
        level = min(slip[i], bound[i])
        if not held[a] and limit[a] > level:
            limit[a] = level
            broke = True
    return broke


@njit_inline
def cross_zero(box, v, v_next) -> bool:
    """Step 4: box (``box[i] = 1``, in place) every joint not boxed yet that ``v_next``
    carries across zero (:func:`boxed`); True if there was one (solve again)."""
    crossed = False
    for i in range(v.shape[0]):
        if not box[i] and boxed(v[i], v_next[i]):
            box[i] = 1
            crossed = True
    return crossed


@njit_inline
def _solve_boxed(Minv, v_free, f_slip, slip, bound, box, dt, v_next, f, held, S, Z,
                 guess) -> int:
    """One pass of steps 2-3 for the boxed set ``box``: friction, new velocity, held mask."""
    nv = v_free.shape[0]
    c = S[0, :nv]
    active, idx, ha = Z[0, :nv], Z[1, :nv], Z[2, :nv]
    for i in range(nv):
        c[i] = v_free[i]
        f[i] = f_slip[i]
        held[i] = False
    for j in range(nv):
        if box[j]:
            for i in range(nv):
                c[i] -= dt * Minv[i, j] * f[j]
    for j in range(nv):
        if box[j]:
            f[j] = 0.0
    for i in range(nv):
        active[i] = 1 if box[i] else 0
    na = 0
    for i in range(nv):
        if active[i]:
            idx[na] = i
            na += 1
    if na > 0:
        W = S[8:8 + na, :na]
        ca, ba, fa, wa = S[1, :na], S[2, :na], S[3, :na], S[4, :na]
        ga = Z[8, :na]
        for a in range(na):
            ba[a] = bound[idx[a]]
        while True:
            for a in range(na):
                ca[a] = c[idx[a]]
                ga[a] = 1 if guess[idx[a]] != 0.0 else 0
                for b in range(na):
                    W[a, b] = dt * Minv[idx[a], idx[b]]
            status = _box_lcp(W, ca, ba, fa, wa, ha[:na], S, Z, 100, ga)
            if status != OK:
                return status
            if not break_away(ha[:na], ba, slip, bound, idx):
                break
        for a in range(na):
            f[idx[a]] = fa[a]
            held[idx[a]] = ha[a] != 0
    for i in range(nv):
        s = c[i]
        for j in range(nv):
            if active[j]:
                s += dt * Minv[i, j] * f[j]
        v_next[i] = 0.0 if held[i] else s
    return OK


@njit_inline
def box_friction(Minv, v, v_free, f_slip, slip, bound, dt, v_next, f, held, S, Z,
                 guess) -> int:
    """Friction of the joints at rest or crossing zero, and the step's new velocity.

    Args:
        Minv: inverse inertia matrix, symmetric, (nv, nv).
        v: velocity at the start of the step, (nv,).
        v_free: velocity after the step with slip friction on the moving joints, (nv,).
        f_slip: that slip friction (zero on joints at rest) [N·m], (nv,).
        slip: slip friction magnitude ``tau_slip(q, v)`` of every joint, (nv,).
        bound: breakaway bounds ``tau_max(q)``, (nv,).
        dt: step [s].
        v_next, f, held: outputs: new velocity, friction over the step, held mask (bool
            or 0/1; not a row of ``Z`` other than its last).
        S, Z: float work array ``(8 + 3 nv, nv)`` and int64 work array ``(9, nv)``.
        guess: joints likely held (nonzero), e.g. those held on the previous step: the
            pivoting starts from them (same solution, fewer pivots), (nv,).

    Returns:
        ``OK`` or an error code of :data:`MESSAGES`.
    """
    nv = v.shape[0]
    box = Z[7, :nv]
    for i in range(nv):
        box[i] = 1 if boxed(v[i], v_free[i]) else 0
    while True:
        status = _solve_boxed(Minv, v_free, f_slip, slip, bound, box, dt, v_next, f, held,
                              S, Z, guess)
        if status != OK:
            return status
        if not cross_zero(box, v, v_next):
            return OK
