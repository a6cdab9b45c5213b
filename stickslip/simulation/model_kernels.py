"""Compiled versions of the friction models and controllers the fast loop supports.

Each supported class (matched by exact type, so that a subclass with other behaviour
never gets a kernel it does not match) is packed into an integer *kind* and rows of a
parameter matrix ``P`` (one row per parameter, one column per joint). The kernels
below evaluate the same formulas as the classes' numpy methods, joint by joint:

- friction: ``tau_slip(q, v)`` and ``tau_max(q)`` (Table I, Eqs. 46-48 of Cai & Song,
  the Stribeck curve), or the smooth torque of ``none`` and ``gaz_panda``;
- controllers: PD, PD + gravity (Eq. 6 without 7) and the Cai-Song regulator
  (Eqs. 6-7), *without* their gravity term ``G(q)``, which the loop handles (it
  cancels against the plant's gravity when the controller's model is the plant).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..controllers import PD, CaiSongRegulator, Controller, PDGravity
from ..friction import (
    CaiSongCase2,
    Coulomb,
    CoulombViscous,
    Exponential,
    ExponentialViscous,
    Friction,
    GazSigmoid,
    NoFriction,
    PositionDependent,
    Stribeck,
    UrdfFriction,
)
from .jit import njit

# friction kinds
F_NONE, F_GAZ, F_COULOMB, F_COULOMB_VISCOUS, F_EXPONENTIAL, F_EXPONENTIAL_VISCOUS, \
    F_STRIBECK, F_POSITION, F_CASE2 = range(9)
SMOOTH_KINDS = (F_NONE, F_GAZ)
# controller kinds
C_PD, C_PD_GRAVITY, C_REGULATOR = range(3)
# rows of P
CTRL_ROWS = 4  # kp, kv, tau_ms, alpha
FRICTION_ROWS = 11
N_PARAM_ROWS = CTRL_ROWS + FRICTION_ROWS


def _rows(friction: Friction, *names: str) -> list:
    return [getattr(friction.p, n) for n in names]


def _position_rows(fr: PositionDependent) -> list:
    has = fr.p.tau_max is not None
    return [fr.p.a, fr.p.b, fr.p.c, fr.p.theta, fr.p.tau_max if has else 0.0,
            1.0 if has else 0.0]


FRICTION_KERNELS: dict[type, tuple[int, Callable[[Friction], list]]] = {
    NoFriction: (F_NONE, lambda fr: []),
    GazSigmoid: (F_GAZ, lambda fr: _rows(fr, "phi1", "phi2", "phi3")),
    Coulomb: (F_COULOMB, lambda fr: [fr.p.a, fr._breakaway]),
    CoulombViscous: (F_COULOMB_VISCOUS, lambda fr: [fr.p.a, fr.p.b, fr._breakaway]),
    UrdfFriction: (F_COULOMB_VISCOUS, lambda fr: [fr.p.a, fr.p.b, fr._breakaway]),
    Exponential: (F_EXPONENTIAL, lambda fr: _rows(fr, "tau_max", "tau_a", "qdot0")),
    ExponentialViscous: (F_EXPONENTIAL_VISCOUS,
                         lambda fr: _rows(fr, "tau_max", "tau_a", "qdot0", "k_v")),
    Stribeck: (F_STRIBECK, lambda fr: _rows(fr, "a", "tau_max", "qdot_s", "delta", "b")),
    PositionDependent: (F_POSITION, _position_rows),  # type: ignore[dict-item]
    CaiSongCase2: (F_CASE2, lambda fr: _rows(fr, "tau_m0", "a0", "b0", "theta0", "tau_b",
                                             "tau_a", "qdot0", "k_v", "a", "b", "theta")),
}

CONTROLLER_KERNELS: dict[type, tuple[int, Callable[[Controller], list]]] = {
    PD: (C_PD, lambda c: [c.p.kp, c.p.kv]),
    PDGravity: (C_PD_GRAVITY, lambda c: [c.p.kp, c.p.kv]),
    CaiSongRegulator: (C_REGULATOR, lambda c: [c.p.kp, c.p.kv, c.tau_ms, c.p.alpha]),
}
GRAVITY_CONTROLLERS = (PDGravity, CaiSongRegulator)


def cancels_gravity(loop) -> bool:
    """The controller compensates gravity with the plant's own ``G`` (no estimate, no
    nominal model): ``G`` then cancels, and the plant can run without gravity."""
    ctrl = loop.controller
    return (type(ctrl) in GRAVITY_CONTROLLERS and ctrl.gravity_model is None
            and (ctrl.model is None or ctrl.model is loop.robot))


def without_gravity(model):
    """A copy of a Pinocchio model with zero gravity (for a loop where it cancels)."""
    free = model.copy()
    free.gravity.linear = np.zeros(3)
    return free


def _pack(rows: list, nv: int, n_rows: int, batch: int | None) -> np.ndarray:
    """Parameter rows, (n_rows, nv); with ``batch``, (batch, n_rows, nv), a value then
    being a scalar, (nv,), or per copy (batch, 1) or (batch, nv)."""
    if batch is None:
        out = np.zeros((n_rows, nv))
        for i, value in enumerate(rows):
            out[i, :] = np.asarray(value, dtype=float)
        return out
    out = np.zeros((batch, n_rows, nv))
    for i, value in enumerate(rows):
        arr = np.asarray(value, dtype=float)
        out[:, i, :] = arr if arr.ndim == 2 else np.broadcast_to(arr, (nv,))
    return out


def _kernel_rows(table: dict, obj, nv: int, n_rows: int,
                 batch: int | None) -> tuple[int, np.ndarray] | None:
    entry = table.get(type(obj))
    if entry is None:
        return None
    kind, rows = entry
    values = rows(obj)
    if any(np.ndim(v) > 1 for v in values) and batch is None:
        return None  # per-copy parameters: only the batch path takes them
    return kind, _pack(values, nv, n_rows, batch)


def pack_friction(friction: Friction, nv: int,
                  batch: int | None = None) -> tuple[int, np.ndarray] | None:
    """``(kind, rows (FRICTION_ROWS, nv))`` for a supported model, else None; with
    ``batch`` = B, rows (B, FRICTION_ROWS, nv), per-copy parameters allowed."""
    return _kernel_rows(FRICTION_KERNELS, friction, nv, FRICTION_ROWS, batch)


def pack_controller(controller: Controller, nv: int,
                    batch: int | None = None) -> tuple[int, np.ndarray] | None:
    """``(kind, rows (CTRL_ROWS, nv))`` for a supported controller, else None; with
    ``batch`` = B, rows (B, CTRL_ROWS, nv), per-copy parameters allowed."""
    return _kernel_rows(CONTROLLER_KERNELS, controller, nv, CTRL_ROWS, batch)


# ------------------------------------------------------------------ kernels
@njit
def friction_eval(kind, P, q, v, slip, f_slip, bound) -> None:
    """Slip magnitude, slip friction on the moving joints, and breakaway bounds.

    ``P`` holds the friction rows; ``f_slip = -sgn(v) tau_slip`` where ``v != 0``
    and 0 elsewhere, or the smooth model's torque for ``none`` and ``gaz_panda``.
    """
    nv = q.shape[0]
    for i in range(nv):
        s = abs(v[i])
        if kind == F_NONE:
            slip[i] = 0.0
            f_slip[i] = 0.0
            bound[i] = 0.0
            continue
        if kind == F_GAZ:
            phi1, phi2, phi3 = P[0, i], P[1, i], P[2, i]
            torque = phi1 / (1.0 + np.exp(-phi2 * (v[i] + phi3))) - phi1 / (
                1.0 + np.exp(-phi2 * phi3))
            slip[i] = abs(torque)
            f_slip[i] = -torque
            bound[i] = 0.0
            continue
        if kind == F_COULOMB:
            slip[i] = P[0, i]
            bound[i] = P[1, i]
        elif kind == F_COULOMB_VISCOUS:
            slip[i] = P[0, i] + P[1, i] * s
            bound[i] = P[2, i]
        elif kind == F_EXPONENTIAL or kind == F_EXPONENTIAL_VISCOUS:
            slip[i] = P[0, i] - P[1, i] * (1.0 - np.exp(-s / P[2, i]))
            if kind == F_EXPONENTIAL_VISCOUS:
                slip[i] = slip[i] + P[3, i] * s
            bound[i] = P[0, i]
        elif kind == F_STRIBECK:
            dip = np.exp(-((s / P[2, i]) ** P[3, i]))
            slip[i] = P[0, i] + (P[1, i] - P[0, i]) * dip + P[4, i] * s
            bound[i] = P[1, i]
        elif kind == F_POSITION:
            ripple = P[0, i] + P[1, i] * np.sin(P[2, i] * q[i] + P[3, i])
            slip[i] = ripple
            bound[i] = P[4, i] if P[5, i] != 0.0 else ripple
        else:  # F_CASE2
            bound[i] = P[0, i] + P[1, i] * np.sin(P[2, i] * q[i] + P[3, i])
            slip[i] = (P[4, i] + P[5, i] * (1.0 - np.exp(-s / P[6, i])) + P[7, i] * s
                       + P[8, i] * np.sin(P[9, i] * q[i] + P[10, i]))
        if v[i] > 0.0:
            f_slip[i] = -slip[i]
        elif v[i] < 0.0:
            f_slip[i] = slip[i]
        else:
            f_slip[i] = 0.0


@njit
def control_eval(kind, P, q, v, qref, vref, u) -> None:
    """The controller's torque without its gravity term [N·m] (``P``: controller rows)."""
    nv = q.shape[0]
    for i in range(nv):
        e = q[i] - qref[i]
        if kind == C_REGULATOR:  # Eqs. (6)-(7) less G
            u[i] = -P[1, i] * v[i] - P[0, i] * e - P[2, i] * np.tanh(P[3, i] * e)
        else:
            u[i] = -P[0, i] * e - P[1, i] * (v[i] - vref[i])
