"""The simulation method interface, and the one registry of methods.

A method integrates a :class:`~.closed_loop.ClosedLoop` from an initial state and hands
its samples and events to a :class:`~.recorder.Recorder`. It is built as
``METHODS[name](loop, options, recorder)`` and has ``run(q0, v0) -> (success, message)``
and a ``stats`` dictionary (counters, and for ``timestep`` which loop ran). A method
module registers itself with :func:`register`; :data:`METHODS` is what
:class:`~.options.SimulationOptions` accepts.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np


class Method(Protocol):
    """What :func:`~.simulator.simulate` needs of a stick/slip method."""

    stats: dict[str, Any]

    def run(self, q0: np.ndarray, v0: np.ndarray) -> tuple[bool, str]:
        """Integrate to the end; False and a message if the run stopped early (a
        :class:`~stickslip.exceptions.SimulationError` raised inside has the same effect)."""
        ...


#: name -> ``factory(loop, options, recorder) -> Method``, in registration order
METHODS: dict[str, Callable[..., Method]] = {}


def register(name: str) -> Callable:
    """Class or factory decorator: make it the method called ``name``."""
    def add(factory: Callable) -> Callable:
        METHODS[name] = factory
        return factory
    return add
