"""No friction at all, for reference runs."""

from __future__ import annotations

from .friction import Friction


class NoFriction(Friction):
    """Frictionless joints: ``tau_slip = 0``, ``tau_max = 0``."""

    name = "none"
    smooth = True

    @staticmethod
    def law(q, v):  # type: ignore[no-untyped-def]
        return 0.0, 0.0
