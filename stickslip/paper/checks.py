"""A paper case's checks: each measured value beside its bar, and whether it passes.

Every check is one dictionary in ``summary.json["checks"]``: ``what`` (the quantity),
``values`` and ``bar`` (per joint, in ``unit``), ``relation`` (``"<="``, ``"<"`` or
``">"``: a value passes if ``value relation bar``; ``"in"``: if it lies in the window
``bar = [low, high]``), ``source`` (where the bar comes from) and
``pass``; :func:`check_line` prints one as a line.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from typing import Any

import numpy as np

RELATIONS = {"<=": operator.le, "<": operator.lt, ">": operator.gt}


def check(what: str, values: Any, bar: Any, unit: str, source: str, relation: str = "<=",
          bar_name: str = "") -> dict[str, Any]:
    """The check ``values relation bar`` (per joint; a scalar bar applies to every joint).

    Args:
        what: the quantity measured (``"|final error|"``).
        values: its value per joint, in ``unit``.
        bar: the bar, scalar or per joint, in ``unit``.
        unit: ``"rad"``, ``"N·m/s"``, or ``""`` for a ratio.
        source: where the bar comes from (``"Theorem 1, Eq. 8"``).
        relation: ``"<="`` or ``"<"``.
        bar_name: the bar's symbol, if it has one (``"q_max"``).
    """
    values = np.atleast_1d(np.asarray(values, dtype=float))
    bar = np.broadcast_to(np.asarray(bar, dtype=float), values.shape)
    passed = RELATIONS[relation](values, bar)
    return {"what": what, "values": values.tolist(), "relation": relation,
            "bar": bar.tolist(), "bar_name": bar_name, "unit": unit, "source": source,
            "pass_per_joint": passed.tolist(), "pass": bool(passed.all())}


def check_window(what: str, values: Any, low: float, high: float, unit: str,
                 source: str) -> dict[str, Any]:
    """The check ``low <= value <= high`` per joint (a missing value, None, fails)."""
    values = np.array([np.nan if v is None else v for v in np.atleast_1d(values)], float)
    with np.errstate(invalid="ignore"):
        passed = (values >= low) & (values <= high)
    return {"what": what, "values": values.tolist(), "relation": "in",
            "bar": [float(low), float(high)], "bar_name": "", "unit": unit, "source": source,
            "pass_per_joint": passed.tolist(), "pass": bool(passed.all())}


def check_line(name: str, entry: dict[str, Any]) -> str:
    """``PASS  name: what = [..] unit <= bar_name = [..] unit (source)``, one line."""
    unit = f" {entry['unit']}" if entry["unit"] else ""
    bar = f"{entry['bar_name']} = " if entry.get("bar_name") else ""
    verdict = "PASS" if entry["pass"] else "FAIL"
    return (f"{verdict}  {name}: {entry['what']} = {_numbers(entry['values'])}{unit} "
            f"{entry['relation']} {bar}{_numbers(entry['bar'])}{unit} ({entry['source']})")


def _numbers(values: Sequence[float]) -> str:
    """``[a, b]``, or ``a`` alone when every joint has the same value (a common bar)."""
    if len(values) > 1 and len(set(values)) == 1:
        return f"{values[0]:.3g}"
    return "[" + ", ".join(f"{v:.3g}" for v in values) + "]"
