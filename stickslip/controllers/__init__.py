"""Joint-torque controllers: the paper's two and the baselines they are compared with.

``CONTROLLERS`` maps each scenario name (``[controller] type = ...``) to its class.
"""

from __future__ import annotations

from typing import Any

from ..exceptions import UnknownNameError
from .controller import Controller
from .pd import PD, PDGravity
from .regulator import CaiSongRegulator, q_max

CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls for cls in (PD, PDGravity, CaiSongRegulator)
}


def make_controller(kind: str, **params: Any) -> Controller:
    """Build the controller named ``kind`` (a key of ``CONTROLLERS``)."""
    cls = CONTROLLERS.get(kind)
    if cls is None:
        raise UnknownNameError("controller type", kind, CONTROLLERS)
    return cls(**params)


__all__ = [
    "CONTROLLERS", "PD", "CaiSongRegulator", "Controller", "PDGravity", "make_controller",
    "q_max",
]
