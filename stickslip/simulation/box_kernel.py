"""The ``timestep`` method's friction solve, as a compiled kernel (one robot, one step).

The same algorithm as :meth:`~.timestep.TimestepSimulator.friction_step` after its
early exits, written in the numba subset with preallocated outputs and status codes
instead of exceptions:

1. every joint at rest or whose free velocity ``v_free`` crosses zero is *boxed*;
2. the boxed joints get the friction in ``|f_i| <= tau_max_i`` that zeroes every
   velocity it can hold: the box-constrained problem ``w = W f + c``,
   ``W = dt M^-1`` (restricted to the boxed joints), solved exactly by block
   principal pivoting (Júdice & Pires, 1994), as :func:`~.stiction.solve_box_lcp`;
3. boxed joints that break away slide on with their slip friction
   ``min(tau_slip, tau_max)`` and the box is re-solved for the rest;
4. a sliding joint carried across zero by the coupling through ``M^-1`` is boxed
   too and the solve repeated.

Held joints end the step with ``v = 0`` exactly.
"""

from __future__ import annotations

import numpy as np

from .jit import njit

OK = 0
NOT_CONVERGED = 1
NOT_SPD = 2

MESSAGES = {
    NOT_CONVERGED: "box-constrained friction solve did not converge",
    NOT_SPD: "the inertia matrix is not positive definite at this state "
             "(check the URDF's masses and inertias)",
}


@njit
def symmetrize_upper(A: np.ndarray) -> None:
    """Copy the upper triangle onto the lower one in place (Pinocchio fills the upper)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i):
            A[i, j] = A[j, i]


@njit
def solve_spd(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> bool:
    """Solve ``A x = b`` by Cholesky (``A`` symmetric positive definite, small); False if not."""
    n = b.shape[0]
    if n == 1:
        if not A[0, 0] > 0.0:
            return False
        x[0] = b[0] / A[0, 0]
        return True
    L = np.zeros((n, n))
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
    y = np.empty(n)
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


@njit
def _box_solution(W, c, bound, state, f, w) -> bool:
    """``f`` for a pivoting state (-1/+1 at a bound, 0 free) and ``w = W f + c``."""
    n = c.shape[0]
    nfree = 0
    for i in range(n):
        f[i] = 0.0 if state[i] == 0 else state[i] * bound[i]
        if state[i] == 0:
            nfree += 1
    if nfree > 0:
        idx = np.empty(nfree, np.int64)
        m = 0
        for i in range(n):
            if state[i] == 0:
                idx[m] = i
                m += 1
        A = np.empty((nfree, nfree))
        rhs = np.empty(nfree)
        for a in range(nfree):
            i = idx[a]
            s = c[i]
            for j in range(n):
                if state[j] != 0:
                    s += W[i, j] * f[j]
            rhs[a] = -s
            for b in range(nfree):
                A[a, b] = W[i, idx[b]]
        x = np.empty(nfree)
        if not solve_spd(A, rhs, x):
            return False
        for a in range(nfree):
            f[idx[a]] = x[a]
    for i in range(n):
        s = c[i]
        for j in range(n):
            s += W[i, j] * f[j]
        w[i] = s
    return True


@njit
def box_lcp(W, c, bound, f, w, held, max_iter=100) -> int:
    """Exact box-constrained solve, :func:`~.stiction.solve_box_lcp` (outputs in place).

    Finds ``f`` with ``|f_i| <= bound_i``, ``w = W f + c``, ``w_i = 0`` where
    ``|f_i| < bound_i`` and ``f_i = -bound_i sgn(w_i)`` elsewhere; sets ``w_i = 0``
    exactly and ``held_i`` on the joints held inside their box.
    """
    n = c.shape[0]
    state = np.empty(n, np.int64)
    fixed = np.empty(n, np.bool_)
    cmax = 0.0
    bmax = 0.0
    for i in range(n):
        fixed[i] = bound[i] <= 0.0
        state[i] = -1 if c[i] > 0 else (1 if c[i] < 0 else 0)
        if fixed[i]:
            state[i] = 1
        cmax = max(cmax, abs(c[i]))
        bmax = max(bmax, bound[i])
    scale_w = 1e-12 * (1.0 + cmax)
    scale_f = 1e-12 * (1.0 + bmax)
    best = n + 1
    stalls = 0
    wrong = np.empty(n, np.bool_)
    for _ in range(max_iter):
        if not _box_solution(W, c, bound, state, f, w):
            return NOT_SPD
        count = 0
        last = -1
        for i in range(n):
            free = state[i] == 0
            wrong[i] = (free and abs(f[i]) > bound[i] + scale_f) or (
                (not free) and (not fixed[i]) and w[i] * state[i] > scale_w)
            if wrong[i]:
                count += 1
                last = i
        if count == 0:
            for i in range(n):
                held[i] = state[i] == 0 and not fixed[i]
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
                    wrong[i] = i == last
        for i in range(n):
            if wrong[i]:
                if state[i] == 0:
                    state[i] = -1 if f[i] < 0 else 1
                else:
                    state[i] = 0
    return NOT_CONVERGED


@njit
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit
def _solve_boxed(Minv, v_free, f_slip, slip, bound, box, dt, v_next, f, held) -> int:
    """One pass of steps 2-3 for the boxed set ``box``: friction, new velocity, held mask."""
    nv = v_free.shape[0]
    c = v_free.copy()
    for i in range(nv):
        f[i] = f_slip[i]
        held[i] = False
    for j in range(nv):
        if box[j]:
            for i in range(nv):
                c[i] -= dt * Minv[i, j] * f[j]
    for j in range(nv):
        if box[j]:
            f[j] = 0.0
    active = np.empty(nv, np.bool_)
    for i in range(nv):
        active[i] = box[i]
    while True:
        na = 0
        for i in range(nv):
            if active[i]:
                na += 1
        if na == 0:
            break
        idx = np.empty(na, np.int64)
        m = 0
        for i in range(nv):
            if active[i]:
                idx[m] = i
                m += 1
        W = np.empty((na, na))
        ca = np.empty(na)
        ba = np.empty(na)
        for a in range(na):
            ca[a] = c[idx[a]]
            ba[a] = bound[idx[a]]
            for b in range(na):
                W[a, b] = dt * Minv[idx[a], idx[b]]
        fa = np.empty(na)
        wa = np.empty(na)
        ha = np.empty(na, np.bool_)
        status = box_lcp(W, ca, ba, fa, wa, ha)
        if status != OK:
            return status
        breakaway = False
        for a in range(na):
            i = idx[a]
            if not ha[a] and min(slip[i], bound[i]) < bound[i]:
                breakaway = True
        if not breakaway:
            for a in range(na):
                f[idx[a]] = fa[a]
                held[idx[a]] = ha[a]
            break
        # Broke away: these joints slide on with their slip friction; re-solve the rest.
        for a in range(na):
            if not ha[a]:
                i = idx[a]
                fs = -_sign(wa[a]) * min(slip[i], bound[i])
                f[i] = fs
                for r in range(nv):
                    c[r] += dt * Minv[r, i] * fs
                active[i] = False
    for i in range(nv):
        s = c[i]
        for j in range(nv):
            if active[j]:
                s += dt * Minv[i, j] * f[j]
        v_next[i] = 0.0 if held[i] else s
    return OK


@njit
def box_friction(Minv, v, v_free, f_slip, slip, bound, dt, v_next, f, held) -> int:
    """Friction of the joints at rest or crossing zero, and the step's new velocity.

    Args:
        Minv: inverse inertia matrix, symmetric, (nv, nv).
        v: velocity at the start of the step, (nv,).
        v_free: velocity after the step with slip friction on the moving joints, (nv,).
        f_slip: that slip friction (zero on joints at rest) [N·m], (nv,).
        slip: slip friction magnitude ``tau_slip(q, v)`` of every joint, (nv,).
        bound: breakaway bounds ``tau_max(q)``, (nv,).
        dt: step [s].
        v_next, f, held: outputs: new velocity, friction over the step, held mask.

    Returns:
        ``OK`` or an error code of :data:`MESSAGES`.
    """
    nv = v.shape[0]
    box = np.empty(nv, np.bool_)
    for i in range(nv):
        box[i] = v[i] == 0.0 or v_free[i] * _sign(v[i]) <= 0.0
    while True:
        status = _solve_boxed(Minv, v_free, f_slip, slip, bound, box, dt, v_next, f, held)
        if status != OK:
            return status
        crossed = False
        for i in range(nv):
            if v[i] != 0.0 and not box[i] and v_next[i] * _sign(v[i]) <= 0.0:
                box[i] = True
                crossed = True
        if not crossed:
            return OK


@njit
def box_friction_many(Minv, v, v_free, f_slip, slip, bound, dt, v_next, f, held,
                      status) -> None:
    """:func:`box_friction` for K copies at once: every argument gains a leading axis K
    (``Minv`` (K, nv, nv), upper triangles as Pinocchio fills them); ``status`` (K,)."""
    for k in range(v.shape[0]):
        symmetrize_upper(Minv[k])
        status[k] = box_friction(Minv[k], v[k], v_free[k], f_slip[k], slip[k], bound[k], dt,
                                 v_next[k], f[k], held[k])
