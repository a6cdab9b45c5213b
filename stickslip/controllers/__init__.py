"""Joint-torque controllers: the paper's two and the baselines they are compared with.

``CONTROLLERS`` maps each scenario name (``[controller] type = ...``) to its class.
"""

from __future__ import annotations

from typing import Any

from ..exceptions import UnknownNameError
from .bang_bang import BangBang
from .computed_torque import ComputedTorque
from .controller import Controller
from .friction_feedforward import FrictionFeedforward
from .pd import PD, PDGravity
from .pid import PID
from .regulator import CaiSongRegulator, q_max

CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls for cls in (PD, PDGravity, PID, ComputedTorque, BangBang, FrictionFeedforward,
                              CaiSongRegulator)
}


def make_controller(kind: str, **params: Any) -> Controller:
    """Build the controller named ``kind`` (a key of ``CONTROLLERS``)."""
    cls = CONTROLLERS.get(kind)
    if cls is None:
        raise UnknownNameError("controller type", kind, CONTROLLERS)
    return cls(**params)


__all__ = [
    "BangBang", "CONTROLLERS", "CaiSongRegulator", "ComputedTorque", "Controller",
    "FrictionFeedforward", "PD", "PDGravity", "PID", "make_controller", "q_max",
]
