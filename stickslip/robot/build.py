"""From a robot file to the model stickslip simulates: parse, check the base, reduce.

:func:`build` runs the steps in order: parse (URDF: :mod:`.urdf`, MJCF: :mod:`.mjcf`);
refuse a floating-base robot unless ``fixed_base`` (:func:`~.joints.floating_base_reason`,
or a free joint in the file); lock the ``lock`` joints and apply the mimic couplings
(:func:`~.joints.reduce_model`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pinocchio as pin

from ..exceptions import URDFError
from .joints import Mimic, floating_base_reason, reduce_model
from .mjcf import build_mjcf_model
from .urdf import build_model, prepared_urdf


@dataclass(frozen=True)
class Built:
    """A built model and what was done to the file's joints on the way.

    Attributes:
        model: the Pinocchio model (mimic joints as Pinocchio mimic joints).
        unconstrained: the same model with every mimic joint free (locked joints removed).
        locked: locked joints -> position [rad or m].
        mimics: the mimic couplings.
        fixed_base: why the root was nailed to the world on purpose (``fixed_base = true``
            on a floating-base robot), else None.
        continuous: names of continuous joints (no position limits).
    """

    model: pin.Model
    unconstrained: pin.Model
    locked: dict[str, float]
    mimics: tuple[Mimic, ...]
    fixed_base: str | None
    continuous: frozenset[str]


def build(path: Path, kind: str = "urdf", fixed_base: bool = False, lock: Any = None) -> Built:
    """Parse ``path`` (``kind`` ``"urdf"`` or ``"mjcf"``) and reduce it to the simulated model.

    Raises:
        URDFError: the file is not a robot stickslip can simulate (the message says why),
            a floating base without ``fixed_base``.
    """
    continuous: frozenset[str] = frozenset()
    if kind == "mjcf":
        model, mimics, free = build_mjcf_model(path, fixed_base)
        reason = f"its free joint '{free}' is locked" if free else None
    else:
        prepared = prepared_urdf(path, fixed_base)
        model, mimics, continuous = build_model(prepared.xml, path), prepared.mimics, \
            prepared.continuous
        reason = (f"its floating joint '{prepared.floating}' is made fixed"
                  if prepared.floating else None)
    legs = floating_base_reason(model)
    if legs is not None and not fixed_base:
        raise URDFError(f"{path}: a floating-base robot (legged or humanoid: {legs}); "
                        "stickslip simulates fixed-base arms and will not nail its trunk to "
                        "the world silently. Set [robot] fixed_base = true to do so on purpose")
    if fixed_base and reason is None:
        reason = legs or "the file's root link is fixed to the world as for any arm"
    model, unconstrained, locked, kept = reduce_model(model, mimics, lock, str(path))
    return Built(model, unconstrained, locked, kept, reason, continuous)
