"""Generalized gravity ``G(q)`` of many configurations at once, compiled.

Pinocchio computes ``G`` one configuration at a time (``computeGeneralizedGravity``)
or, batched, as ``rneaInParallel(q, 0, 0)``, which runs the whole RNEA with zero
velocity and acceleration: about 0.6 of an ``aba`` call per configuration on the UR5.
A batch run that records its torques needs ``G`` at every recorded sample (``B x N``
configurations), so that cost showed. This module reads the kinematic tree from the
Pinocchio model once (parents, joint placements, joint axes, masses and centres of
mass) and evaluates, for each configuration, the derivative of the potential energy
``V = -sum_k m_k g . p_k`` (``p_k``: centre of mass of body k, ``g``: the model's
gravity):

- revolute joint i, world axis ``w_i`` through ``o_i``:
  ``G_i = -w_i . ((h_i - m_i o_i) x g)``;
- prismatic joint i: ``G_i = -m_i (g . w_i)``;

where ``m_i`` is the mass of the subtree that joint i carries and ``h_i`` its first
moment of mass ``sum_k m_k p_k``. It supports trees of 1-DOF revolute and prismatic
joints (what URDF arms load as); :func:`pack_gravity` returns None for any other model,
and callers then use ``rneaInParallel``. Tests check it against
``pin.computeGeneralizedGravity``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .jit import HAVE_NUMBA, njit

REVOLUTE, PRISMATIC = 0, 1
_TEST_ANGLE = 0.7  # [rad or m] where each joint's transform is checked against the formula


class GravityPack(NamedTuple):
    """The kinematic tree of a model, as arrays the kernel reads (joint 0: the world)."""

    parent: np.ndarray  # (nj,) int
    kind: np.ndarray  # (nj,) int: REVOLUTE or PRISMATIC
    axis: np.ndarray  # (nj, 3): unit axis in the joint frame
    R_place: np.ndarray  # (nj, 3, 3): joint placement in its parent's frame
    t_place: np.ndarray  # (nj, 3)
    mass: np.ndarray  # (nj,)
    lever: np.ndarray  # (nj, 3): centre of mass in the joint frame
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
    S = np.asarray(jdata.S, dtype=float).reshape(6)
    linear, angular = S[:3], S[3:]
    M = jdata.M
    if np.allclose(linear, 0.0) and abs(np.linalg.norm(angular) - 1.0) < 1e-12:
        kind, axis = REVOLUTE, angular
        ok = (np.allclose(M.rotation, _rotation(axis, _TEST_ANGLE), atol=1e-12)
              and np.allclose(M.translation, 0.0, atol=1e-12))
    elif np.allclose(angular, 0.0) and abs(np.linalg.norm(linear) - 1.0) < 1e-12:
        kind, axis = PRISMATIC, linear
        ok = (np.allclose(M.rotation, np.eye(3), atol=1e-12)
              and np.allclose(M.translation, _TEST_ANGLE * axis, atol=1e-12))
    else:
        return None
    return (kind, axis.copy()) if ok else None


def pack_gravity(model: pin.Model) -> GravityPack | None:
    """The arrays of :class:`GravityPack` for ``model``, or None if a joint is not a
    1-DOF revolute or prismatic joint (or the parents are not numbered before their
    children, as Pinocchio numbers them)."""
    nj = model.njoints
    parent = np.zeros(nj, np.int64)
    kind = np.zeros(nj, np.int64)
    axis = np.zeros((nj, 3))
    R_place = np.zeros((nj, 3, 3))
    t_place = np.zeros((nj, 3))
    mass, lever = np.zeros(nj), np.zeros((nj, 3))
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
        idx_q[i], idx_v[i] = model.joints[i].idx_q, model.joints[i].idx_v
    return GravityPack(parent, kind, axis, R_place, t_place, mass, lever, idx_q, idx_v)


@njit
def gravity_many(parent, kind, axis, R_place, t_place, mass, lever, idx_q, idx_v,
                 gravity, Q, out) -> None:
    """``out[n] = G(Q[n])`` for every row of ``Q`` (N, nq); ``out`` is (N, nv)."""
    nj = parent.shape[0]
    R = np.zeros((nj, 3, 3))
    p = np.zeros((nj, 3))
    h = np.zeros((nj, 3))
    m = np.zeros(nj)
    A = np.zeros((3, 3))
    Rj = np.zeros((3, 3))
    t = np.zeros(3)
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    for i in range(3):
        R[0, i, i] = 1.0
    for n in range(Q.shape[0]):
        # forward: world placement of every joint frame, and its body's centre of mass
        for i in range(1, nj):
            lam = parent[i]
            for r in range(3):
                t[r] = p[lam, r]
                for c in range(3):
                    t[r] += R[lam, r, c] * t_place[i, c]
                    acc = 0.0
                    for k in range(3):
                        acc += R[lam, r, k] * R_place[i, k, c]
                    A[r, c] = acc
            x = Q[n, idx_q[i]]
            ax, ay, az = axis[i, 0], axis[i, 1], axis[i, 2]
            if kind[i] == REVOLUTE:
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
            m[i] = mass[i]
            for r in range(3):
                com = p[i, r] + R[i, r, 0] * lever[i, 0] + R[i, r, 1] * lever[i, 1] \
                    + R[i, r, 2] * lever[i, 2]
                h[i, r] = mass[i] * com
        # backward: subtree masses and first moments, and each joint's torque
        for i in range(nj - 1, 0, -1):
            wx = R[i, 0, 0] * axis[i, 0] + R[i, 0, 1] * axis[i, 1] + R[i, 0, 2] * axis[i, 2]
            wy = R[i, 1, 0] * axis[i, 0] + R[i, 1, 1] * axis[i, 1] + R[i, 1, 2] * axis[i, 2]
            wz = R[i, 2, 0] * axis[i, 0] + R[i, 2, 1] * axis[i, 1] + R[i, 2, 2] * axis[i, 2]
            if kind[i] == REVOLUTE:
                rx = h[i, 0] - m[i] * p[i, 0]
                ry = h[i, 1] - m[i] * p[i, 1]
                rz = h[i, 2] - m[i] * p[i, 2]
                out[n, idx_v[i]] = -(wx * (ry * gz - rz * gy) + wy * (rz * gx - rx * gz)
                                     + wz * (rx * gy - ry * gx))
            else:
                out[n, idx_v[i]] = -m[i] * (gx * wx + gy * wy + gz * wz)
            lam = parent[i]
            if lam > 0:
                m[lam] += m[i]
                for r in range(3):
                    h[lam, r] += h[i, r]


def compiled_gravity(model: pin.Model) -> GravityPack | None:
    """The pack of ``model`` when the compiled kernel pays (numba installed), else None:
    without numba the kernel runs as plain Python, far slower than Pinocchio's RNEA."""
    return pack_gravity(model) if HAVE_NUMBA else None


def gravity_rows(pack: GravityPack, gravity: np.ndarray, Q: np.ndarray, out: np.ndarray,
                 threads: int = 1) -> np.ndarray:
    """``G`` of every row of ``Q`` (N, nq) under the gravity vector ``gravity`` (3,),
    into ``out`` (N, nv, C order), on ``threads`` threads (the kernel releases the GIL)."""
    Q = np.ascontiguousarray(Q, dtype=float)
    gravity = np.array(gravity, dtype=float)
    if threads <= 1 or Q.shape[0] < 2 * threads:
        gravity_many(*pack, gravity, Q, out)
        return out
    from concurrent.futures import ThreadPoolExecutor

    bounds = np.linspace(0, Q.shape[0], threads + 1).astype(int)
    with ThreadPoolExecutor(max_workers=threads) as ex:
        jobs = [ex.submit(gravity_many, *pack, gravity, Q[a:b], out[a:b])
                for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        for job in jobs:
            job.result()
    return out
