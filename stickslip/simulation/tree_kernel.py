"""``G(q)`` and ``M(q)^-1`` of many configurations at once, compiled from a model's tree.

Batch runs need two quantities Pinocchio gives only one configuration per Python
call, or at the price of a whole algorithm: ``G`` at every recorded sample
(``rneaInParallel(q, 0, 0)`` runs the full RNEA, about 0.6 ``aba`` per configuration
on the UR5) and ``M^-1`` for every copy that needs a friction box solve
(``computeMinverse``, one Python call per copy, which holds the GIL). This module
reads the kinematic tree from the Pinocchio model once (parents, joint placements,
joint axes, masses, centres of mass, rotational inertias, armature) and evaluates, for
each configuration, with world-frame quantities:

- ``G``, the derivative of the potential energy ``V = -sum_k m_k g . p_k``
  (``p_k``: centre of mass of body k; ``g``: the model's gravity). With ``m_i`` the
  mass of the subtree joint i carries and ``h_i`` its first moment ``sum_k m_k p_k``:
  revolute joint i (world axis ``w_i`` through ``o_i``): ``G_i = -w_i . ((h_i - m_i
  o_i) x g)``; prismatic: ``G_i = -m_i (g . w_i)``.
- ``M``, by the composite-rigid-body algorithm: ``M_ji = S_j . (I^c_i S_i)`` for j an
  ancestor of i (or i), with ``S`` the joint's unit twist at the world origin
  (revolute: ``(w, o x w)``, prismatic: ``(0, w)``) and ``I^c_i`` the spatial inertia
  of the subtree of i there (mass, first moment, rotational inertia about the origin);
  plus the armature on the diagonal. Then ``M^-1`` by Cholesky.

It supports trees of 1-DOF revolute and prismatic joints (what URDF arms load as);
:func:`pack_tree` returns None for any other model, and callers then use Pinocchio's
calls. Tests check both against ``computeGeneralizedGravity``, ``crba`` and
``computeMinverse``.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .jit import HAVE_NUMBA, njit, njit_inline, njit_threads, prange, use_threads
from .linalg_kernel import cholesky

REVOLUTE, PRISMATIC = 0, 1
_TEST_ANGLE = 0.7  # [rad or m] where each joint's transform is checked against the formula


class TreePack(NamedTuple):
    """The kinematic tree of a model, as arrays the kernels read (joint 0: the world)."""

    parent: np.ndarray  # (nj,) int
    kind: np.ndarray  # (nj,) int: REVOLUTE or PRISMATIC
    axis: np.ndarray  # (nj, 3): unit axis in the joint frame
    R_place: np.ndarray  # (nj, 3, 3): joint placement in its parent's frame
    t_place: np.ndarray  # (nj, 3)
    mass: np.ndarray  # (nj,)
    lever: np.ndarray  # (nj, 3): centre of mass in the joint frame
    inertia: np.ndarray  # (nj, 3, 3): rotational inertia about the centre of mass, joint frame
    armature: np.ndarray  # (nj,)
    idx_q: np.ndarray  # (nj,) int
    idx_v: np.ndarray  # (nj,) int


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return c * np.eye(3) + s * K + (1.0 - c) * np.outer(axis, axis)


def _joint_axis(joint, nq: int) -> tuple[int, np.ndarray] | None:
    """``(kind, unit axis)`` of a 1-DOF revolute or prismatic joint, else None: the
    axis is read from Pinocchio's motion subspace, and the joint's own transform at a
    test position must equal a rotation about (or a translation along) it."""
    if joint.nq != 1 or joint.nv != 1:
        return None
    jdata = joint.createData()
    q = np.zeros(nq)
    q[joint.idx_q] = _TEST_ANGLE  # the joint reads its own entry of the model's q
    joint.calc(jdata, q)
    M = jdata.M
    found = _axis_of(np.asarray(jdata.S, dtype=float).reshape(6).tobytes(),
                     np.asarray(M.rotation, dtype=float).tobytes(),
                     np.asarray(M.translation, dtype=float).tobytes())
    return None if found is None else (found[0], np.array(found[1]))


@functools.lru_cache(maxsize=256)
def _axis_of(S: bytes, rotation: bytes, translation: bytes) -> tuple[int, tuple] | None:
    """:func:`_joint_axis`'s answer from the joint's motion subspace ``S`` (6,) and its
    transform at the test position (bytes of float64 arrays: the check, numpy's
    ``allclose`` several times, is most of :func:`pack_tree`'s cost, and a simulation
    packs its model at every run)."""
    S6 = np.frombuffer(S)
    R, t = np.frombuffer(rotation).reshape(3, 3), np.frombuffer(translation)
    linear, angular = S6[:3], S6[3:]
    if np.allclose(linear, 0.0) and abs(np.linalg.norm(angular) - 1.0) < 1e-12:
        kind, axis = REVOLUTE, angular
        ok = (np.allclose(R, _rotation(axis, _TEST_ANGLE), atol=1e-12)
              and np.allclose(t, 0.0, atol=1e-12))
    elif np.allclose(angular, 0.0) and abs(np.linalg.norm(linear) - 1.0) < 1e-12:
        kind, axis = PRISMATIC, linear
        ok = (np.allclose(R, np.eye(3), atol=1e-12)
              and np.allclose(t, _TEST_ANGLE * axis, atol=1e-12))
    else:
        return None
    return (kind, tuple(axis)) if ok else None


def pack_tree(model: pin.Model) -> TreePack | None:
    """The arrays of :class:`TreePack` for ``model``, or None if a joint is not a
    1-DOF revolute or prismatic joint (or the parents are not numbered before their
    children, as Pinocchio numbers them)."""
    nj = model.njoints
    parent = np.zeros(nj, np.int64)
    kind = np.zeros(nj, np.int64)
    axis = np.zeros((nj, 3))
    R_place = np.zeros((nj, 3, 3))
    t_place = np.zeros((nj, 3))
    mass, lever = np.zeros(nj), np.zeros((nj, 3))
    inertia, armature = np.zeros((nj, 3, 3)), np.zeros(nj)
    idx_q, idx_v = np.zeros(nj, np.int64), np.zeros(nj, np.int64)
    R_place[0] = np.eye(3)
    for i in range(1, nj):
        found = _joint_axis(model.joints[i], model.nq)
        if found is None or not 0 <= model.parents[i] < i:
            return None
        kind[i], axis[i] = found
        parent[i] = model.parents[i]
        R_place[i] = model.jointPlacements[i].rotation
        t_place[i] = model.jointPlacements[i].translation
        mass[i] = model.inertias[i].mass
        lever[i] = model.inertias[i].lever
        inertia[i] = model.inertias[i].inertia
        idx_q[i], idx_v[i] = model.joints[i].idx_q, model.joints[i].idx_v
        armature[i] = model.armature[idx_v[i]]
    return TreePack(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature,
                    idx_q, idx_v)


@njit_inline
def _place(parent, kind, axis, R_place, t_place, q, idx_q, R, p, A, Rj, t) -> None:
    """World rotation ``R[i]`` and origin ``p[i]`` of every joint frame at ``q``
    (``R[0]``, ``p[0]``: the world; ``A``, ``Rj``, ``t``: work arrays)."""
    for i in range(1, parent.shape[0]):
        lam = parent[i]
        for r in range(3):
            t[r] = p[lam, r]
            for c in range(3):
                t[r] += R[lam, r, c] * t_place[i, c]
                acc = 0.0
                for k in range(3):
                    acc += R[lam, r, k] * R_place[i, k, c]
                A[r, c] = acc
        x = q[idx_q[i]]
        ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
        if kind[i] == REVOLUTE:  # Rodrigues' rotation about the unit axis
            co, si = np.cos(x), np.sin(x)
            v1 = 1.0 - co
            Rj[0, 0] = co + v1 * ax * ax
            Rj[0, 1] = v1 * ax * ay - si * az
            Rj[0, 2] = v1 * ax * az + si * ay
            Rj[1, 0] = v1 * ay * ax + si * az
            Rj[1, 1] = co + v1 * ay * ay
            Rj[1, 2] = v1 * ay * az - si * ax
            Rj[2, 0] = v1 * az * ax - si * ay
            Rj[2, 1] = v1 * az * ay + si * ax
            Rj[2, 2] = co + v1 * az * az
            for r in range(3):
                p[i, r] = t[r]
                for c in range(3):
                    R[i, r, c] = A[r, 0] * Rj[0, c] + A[r, 1] * Rj[1, c] + A[r, 2] * Rj[2, c]
        else:
            for r in range(3):
                p[i, r] = t[r] + x * (A[r, 0] * ax + A[r, 1] * ay + A[r, 2] * az)
                for c in range(3):
                    R[i, r, c] = A[r, c]


@njit
def work_arrays(nj: int):
    """Work arrays of the kinematics pass (:func:`_place`) for a tree of ``nj`` joints:
    ``R`` (nj, 3, 3) with the world's identity at 0, ``p`` (nj, 3), ``A``, ``Rj`` (3, 3),
    ``t`` (3,)."""
    R = np.zeros((nj, 3, 3))
    for i in range(3):
        R[0, i, i] = 1.0
    return R, np.zeros((nj, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3)


@njit_inline
def gravity_one(parent, kind, axis, R_place, t_place, mass, lever, idx_q, idx_v, gravity,
                q, out, R, p, A, Rj, t, h, m) -> None:
    """``out = G(q)`` (nv,), as :func:`gravity_many` computes it (the others are work
    arrays: those of :func:`work_arrays`, ``h`` (nj, 3) and ``m`` (nj,))."""
    nj = parent.shape[0]
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    _place(parent, kind, axis, R_place, t_place, q, idx_q, R, p, A, Rj, t)
    for i in range(1, nj):
        m[i] = mass[i]
        for r in range(3):
            h[i, r] = mass[i] * (p[i, r] + R[i, r, 0] * lever[i, 0] + R[i, r, 1] * lever[i, 1]
                                 + R[i, r, 2] * lever[i, 2])
    for i in range(nj - 1, 0, -1):
        wx = R[i, 0, 0] * axis[i, 0] + R[i, 0, 1] * axis[i, 1] + R[i, 0, 2] * axis[i, 2]
        wy = R[i, 1, 0] * axis[i, 0] + R[i, 1, 1] * axis[i, 1] + R[i, 1, 2] * axis[i, 2]
        wz = R[i, 2, 0] * axis[i, 0] + R[i, 2, 1] * axis[i, 1] + R[i, 2, 2] * axis[i, 2]
        if kind[i] == REVOLUTE:
            rx = h[i, 0] - m[i] * p[i, 0]
            ry = h[i, 1] - m[i] * p[i, 1]
            rz = h[i, 2] - m[i] * p[i, 2]
            out[idx_v[i]] = -(wx * (ry * gz - rz * gy) + wy * (rz * gx - rx * gz)
                              + wz * (rx * gy - ry * gx))
        else:
            out[idx_v[i]] = -m[i] * (gx * wx + gy * wy + gz * wz)
        lam = parent[i]
        if lam > 0:
            m[lam] += m[i]
            for r in range(3):
                h[lam, r] += h[i, r]


@njit
def gravity_many(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature,
                 idx_q, idx_v, gravity, Q, out) -> None:
    """``out[n] = G(Q[n])`` for every row of ``Q`` (N, nq); ``out`` is (N, nv)."""
    nj = parent.shape[0]
    R, p, A, Rj, t = work_arrays(nj)
    h, m = np.zeros((nj, 3)), np.zeros(nj)
    for n in range(Q.shape[0]):
        gravity_one(parent, kind, axis, R_place, t_place, mass, lever, idx_q, idx_v, gravity,
                    Q[n], out[n], R, p, A, Rj, t, h, m)


@njit_threads
def gravity_many_threads(parent, kind, axis, R_place, t_place, mass, lever, inertia,
                         armature, idx_q, idx_v, gravity, Q, out, slices) -> None:
    """:func:`gravity_many` on ``slices`` slices of the rows, one per ``prange`` thread."""
    N = Q.shape[0]
    for k in prange(slices):
        a, b = k * N // slices, (k + 1) * N // slices
        gravity_many(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature,
                     idx_q, idx_v, gravity, Q[a:b], out[a:b])


@njit_inline
def body_at_origin(i, kind, axis, mass, lever, inertia, R, p, m, h, J, S, A, c) -> None:
    """Body ``i`` at the world origin, from its joint frame ``R[i]``, ``p[i]``: mass
    ``m[i]``, first moment ``h[i]`` (3,), rotational inertia ``J[i]`` (3, 3) about the
    origin, and its joint's unit twist ``S[i] = (angular, linear)`` there (``A`` (3, 3),
    ``c`` (3,): work)."""
    for r in range(3):  # the body's centre of mass in the world
        c[r] = p[i, r] + R[i, r, 0] * lever[i, 0] + R[i, r, 1] * lever[i, 1] \
            + R[i, r, 2] * lever[i, 2]
    for r in range(3):
        for k in range(3):
            A[r, k] = R[i, r, 0] * inertia[i, 0, k] + R[i, r, 1] * inertia[i, 1, k] \
                + R[i, r, 2] * inertia[i, 2, k]
    cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
    for r in range(3):
        for k in range(3):
            Iw = A[r, 0] * R[i, k, 0] + A[r, 1] * R[i, k, 1] + A[r, 2] * R[i, k, 2]
            J[i, r, k] = Iw + mass[i] * ((cc if r == k else 0.0) - c[r] * c[k])
        h[i, r] = mass[i] * c[r]
    m[i] = mass[i]
    w0 = R[i, 0, 0] * axis[i, 0] + R[i, 0, 1] * axis[i, 1] + R[i, 0, 2] * axis[i, 2]
    w1 = R[i, 1, 0] * axis[i, 0] + R[i, 1, 1] * axis[i, 1] + R[i, 1, 2] * axis[i, 2]
    w2 = R[i, 2, 0] * axis[i, 0] + R[i, 2, 1] * axis[i, 1] + R[i, 2, 2] * axis[i, 2]
    if kind[i] == REVOLUTE:
        S[i, 0], S[i, 1], S[i, 2] = w0, w1, w2
        S[i, 3] = p[i, 1] * w2 - p[i, 2] * w1
        S[i, 4] = p[i, 2] * w0 - p[i, 0] * w2
        S[i, 5] = p[i, 0] * w1 - p[i, 1] * w0
    else:
        S[i, 0], S[i, 1], S[i, 2] = 0.0, 0.0, 0.0
        S[i, 3], S[i, 4], S[i, 5] = w0, w1, w2


@njit_inline
def _mass_matrix(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature,
                 idx_q, idx_v, q, M, R, p, A, Rj, t, m, h, J, S) -> None:
    """``M(q)`` into ``M`` (nv, nv), full, by the composite-rigid-body algorithm."""
    nj = parent.shape[0]
    _place(parent, kind, axis, R_place, t_place, q, idx_q, R, p, A, Rj, t)
    for i in range(1, nj):
        body_at_origin(i, kind, axis, mass, lever, inertia, R, p, m, h, J, S, A, t)
    for i in range(nj - 1, 0, -1):  # subtree i is complete: its children come after it
        om0, om1, om2 = S[i, 0], S[i, 1], S[i, 2]
        v0, v1, v2 = S[i, 3], S[i, 4], S[i, 5]
        h0, h1, h2 = h[i, 0], h[i, 1], h[i, 2]
        # momentum of the subtree moving with S[i]: f = m v - h x om, n = h x v + J om
        f0 = m[i] * v0 - (h1 * om2 - h2 * om1)
        f1 = m[i] * v1 - (h2 * om0 - h0 * om2)
        f2 = m[i] * v2 - (h0 * om1 - h1 * om0)
        n0 = h1 * v2 - h2 * v1 + J[i, 0, 0] * om0 + J[i, 0, 1] * om1 + J[i, 0, 2] * om2
        n1 = h2 * v0 - h0 * v2 + J[i, 1, 0] * om0 + J[i, 1, 1] * om1 + J[i, 1, 2] * om2
        n2 = h0 * v1 - h1 * v0 + J[i, 2, 0] * om0 + J[i, 2, 1] * om1 + J[i, 2, 2] * om2
        col = idx_v[i]
        j = i
        while j > 0:
            val = (S[j, 0] * n0 + S[j, 1] * n1 + S[j, 2] * n2
                   + S[j, 3] * f0 + S[j, 4] * f1 + S[j, 5] * f2)
            M[idx_v[j], col] = val
            M[col, idx_v[j]] = val
            j = parent[j]
        M[col, col] += armature[i]
        lam = parent[i]
        if lam > 0:
            m[lam] += m[i]
            for r in range(3):
                h[lam, r] += h[i, r]
                for k in range(3):
                    J[lam, r, k] += J[i, r, k]


@njit_inline
def _spd_inverse(M, out, L) -> bool:
    """``out = M^-1`` by Cholesky (``M`` symmetric, n x n; ``L`` work); False if ``M`` is
    not positive definite."""
    n = M.shape[0]
    if not cholesky(M, L, n):
        return False
    # out = L^-T L^-1: invert L in place of out's lower triangle, then multiply
    for j in range(n):
        out[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * out[k, j]
            out[i, j] = s / L[i, i]
    for i in range(n):
        for j in range(i + 1):
            s = 0.0
            for k in range(i, n):
                s += out[k, i] * out[k, j]
            L[i, j] = s
    for i in range(n):
        for j in range(i + 1):
            out[i, j] = L[i, j]
            out[j, i] = L[i, j]
    return True


@njit_inline
def inverse_inertia_one(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature,
                        idx_q, idx_v, q, Minv, M, L, R, p, A, Rj, t, m, h, J, S) -> bool:
    """``Minv = M(q)^-1`` (nv, nv), full; False if ``M`` is not positive definite (the
    others are work arrays, as in :func:`inverse_inertia_many`)."""
    _mass_matrix(parent, kind, axis, R_place, t_place, mass, lever, inertia, armature,
                 idx_q, idx_v, q, M, R, p, A, Rj, t, m, h, J, S)
    return _spd_inverse(M, Minv, L)


@njit
def inverse_inertia_many(parent, kind, axis, R_place, t_place, mass, lever, inertia,
                         armature, idx_q, idx_v, Q, rows, Minv, ok) -> None:
    """``Minv[k] = M(Q[rows[k]])^-1`` (K, nv, nv), full; ``ok[k]`` False where ``M`` is not
    positive definite."""
    nj = parent.shape[0]
    nv = Minv.shape[1]
    R, p, A, Rj, t = work_arrays(nj)
    m, h, J, S = np.zeros(nj), np.zeros((nj, 3)), np.zeros((nj, 3, 3)), np.zeros((nj, 6))
    M, L = np.zeros((nv, nv)), np.zeros((nv, nv))
    for k in range(rows.shape[0]):
        ok[k] = inverse_inertia_one(parent, kind, axis, R_place, t_place, mass, lever, inertia,
                                    armature, idx_q, idx_v, Q[rows[k]], Minv[k], M, L, R, p,
                                    A, Rj, t, m, h, J, S)


def compiled_tree(model: pin.Model) -> TreePack | None:
    """The pack of ``model`` when the compiled kernels pay (numba installed), else None:
    without numba they run as plain Python, far slower than Pinocchio's calls."""
    return pack_tree(model) if HAVE_NUMBA else None


def gravity_rows(pack: TreePack, gravity: np.ndarray, Q: np.ndarray, out: np.ndarray,
                 threads: int = 1) -> np.ndarray:
    """``G`` of every row of ``Q`` (N, nq) under the gravity vector ``gravity`` (3,),
    into ``out`` (N, nv, C order), on up to ``threads`` of numba's threads."""
    Q = np.ascontiguousarray(Q, dtype=float)
    gravity = np.array(gravity, dtype=float)
    if threads > 1 and Q.shape[0] >= 2 * threads:
        with use_threads(threads) as n:
            if n > 1:
                gravity_many_threads(*pack, gravity, Q, out, n)
                return out
    # one thread: not through numba's parallel layer, whose OpenMP state a process
    # forked after using it cannot use again (numba then terminates that process)
    gravity_many(*pack, gravity, Q, out)
    return out
