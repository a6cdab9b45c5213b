"""Stick/slip events: the one table of their kinds, and the event record.

The compiled loops write :class:`EventKind`'s integer values; :class:`Event` and saved
files hold its labels (``"stick"``, ``"slip"``, ``"reverse"``).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class EventKind(IntEnum):
    """The kinds of stick/slip event: the one table of them. The compiled loops write
    these integer values; :attr:`Event.kind` and saved files hold :attr:`label`."""

    STICK = 0  # came to rest and is held
    SLIP = 1  # broke away
    REVERSE = 2  # reached zero velocity and could not be held

    @property
    def label(self) -> str:
        return self.name.lower()


EVENT_KINDS = tuple(k.label for k in EventKind)  # ("stick", "slip", "reverse"), by code


@dataclass(frozen=True)
class Event:
    """A stick/slip transition of one joint.

    Attributes:
        t: time [s].
        joint: joint index (velocity order).
        kind: ``"stick"`` (came to rest and is held), ``"slip"`` (broke away) or
            ``"reverse"`` (reached zero velocity and could not be held).
    """

    t: float
    joint: int
    kind: str
