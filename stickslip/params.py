"""Declared parameters: validated and broadcast once, at construction.

Friction models and controllers declare their parameters as :class:`Param` entries.
:func:`resolve_params` turns user values (scalars, per-joint lists, or arrays with a
leading batch axis ``(B, nv)``) into read-only float arrays, checks that they are
finite and respect their sign constraint, and names the parameter, its owner and the
offending joint in any error. Lengths are checked against the robot when the owner is
bound to one (:func:`check_joint_shape`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .exceptions import ParameterError, UnknownNameError

REQUIRED = object()


@dataclass(frozen=True)
class Param:
    """One declared parameter.

    Attributes:
        name: the key in scenario files and the keyword in Python (the paper's symbol).
        default: value used when the parameter is not given; ``REQUIRED`` if it must be.
        minimum: lower bound (inclusive unless ``strict``); ``None`` for none.
        strict: require ``value > minimum`` instead of ``>=``.
        kind: ``"joint"`` (scalar or one value per joint, float array), ``"scalar"``
            (one float), ``"str"``, ``"bool"`` or ``"any"`` (passed through).
        doc: one line with the meaning and unit.
    """

    name: str
    default: Any = REQUIRED
    minimum: float | None = 0.0
    strict: bool = False
    kind: str = "joint"
    doc: str = ""


def resolve_params(owner: str, specs: Sequence[Param], values: Mapping[str, Any]) -> dict:
    """Validate ``values`` against ``specs``; return the full parameter dictionary.

    Args:
        owner: what the parameters belong to, for messages (``"friction 'coulomb'"``).
        specs: the declared parameters.
        values: user values by name; unknown names are an error.

    Returns:
        name -> value; floats as read-only arrays of shape ``()``, ``(nv,)`` or
        ``(B, nv)``; parameters left at a ``None`` default stay ``None``.
    """
    by_name = {p.name: p for p in specs}
    for key in values:
        if key not in by_name:
            raise UnknownNameError(f"parameter of {owner}", key, by_name)
    out: dict[str, Any] = {}
    for p in specs:
        if p.name in values:
            raw = values[p.name]
        elif p.default is REQUIRED:
            raise ParameterError(f"{owner}: missing required parameter '{p.name}' ({p.doc})")
        else:
            raw = p.default
        out[p.name] = None if raw is None else _convert(owner, p, raw)
    return out


def _convert(owner: str, p: Param, raw: Any) -> Any:
    if p.kind == "str":
        if not isinstance(raw, str):
            raise ParameterError(f"{owner}: '{p.name}' must be a string, got {raw!r}")
        return raw
    if p.kind == "bool":
        if not isinstance(raw, (bool, np.bool_)):
            raise ParameterError(f"{owner}: '{p.name}' must be true or false, got {raw!r}")
        return bool(raw)
    if p.kind == "any":
        return raw
    arr = _as_float_array(owner, p.name, raw)
    if p.kind == "scalar" and arr.ndim != 0:
        raise ParameterError(f"{owner}: '{p.name}' must be a single number, got {raw!r}")
    _check_sign(owner, p, arr)
    arr.setflags(write=False)
    return arr


def _as_float_array(owner: str, name: str, raw: Any) -> np.ndarray:
    if isinstance(raw, (bool, np.bool_, str)):
        raise ParameterError(
            f"{owner}: '{name}' must be a number or a list of numbers, got {raw!r}")
    try:
        arr = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{owner}: '{name}' must be a number or a list of numbers, got {raw!r}"
        ) from None
    if arr.ndim > 2:
        raise ParameterError(
            f"{owner}: '{name}' has shape {arr.shape}; expected (), (nv,) or (B, nv)")
    bad = ~np.isfinite(arr)
    if bad.any():
        where = "" if arr.ndim == 0 else f" at index {int(np.argwhere(bad)[0][-1])}"
        raise ParameterError(f"{owner}: '{name}' must be finite, got {raw!r}{where}")
    return arr


def _check_sign(owner: str, p: Param, arr: np.ndarray) -> None:
    if p.minimum is None:
        return
    bad = arr <= p.minimum if p.strict else arr < p.minimum
    if bad.any():
        rel = ">" if p.strict else ">="
        where = "" if arr.ndim == 0 else f" (index {int(np.argwhere(bad)[0][-1])})"
        value = arr[bad].flat[0]
        raise ParameterError(
            f"{owner}: '{p.name}' must be {rel} {p.minimum:g}, got {value:g}{where}")


def check_joint_shape(owner: str, params: Mapping[str, Any], specs: Sequence[Param],
                      nv: int, joint_names: Sequence[str]) -> None:
    """Check that every per-joint parameter broadcasts against ``nv`` joints."""
    for p in specs:
        value = params.get(p.name)
        if p.kind != "joint" or value is None or value.ndim == 0:
            continue
        if value.shape[-1] not in (1, nv):
            raise ParameterError(
                f"{owner}: '{p.name}' has {value.shape[-1]} values but the robot has "
                f"nv = {nv} joints ({', '.join(joint_names)}); give one number or {nv}"
            )


def joint_vector(owner: str, name: str, raw: Any, nv: int,
                 joint_names: Sequence[str]) -> np.ndarray:
    """A finite float vector of length ``nv`` (a scalar broadcasts), for states and set-points."""
    arr = _as_float_array(owner, name, raw)
    if arr.ndim == 0:
        return np.full(nv, float(arr))
    if arr.shape != (nv,):
        raise ParameterError(
            f"{owner}: '{name}' has {arr.size} values but the robot has nv = {nv} joints "
            f"({', '.join(joint_names)})"
        )
    return arr.copy()
