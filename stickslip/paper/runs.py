"""Shared machinery of the paper cases: the shipped scenario, its variants, parallel runs."""

from __future__ import annotations

import importlib.resources
import os
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..scenario import Scenario, tomllib
from ..results.summary import summarize
from ..results import Trajectory


@dataclass(frozen=True)
class Variant:
    """One run of a case: the case's scenario with some values changed.

    Attributes:
        name: file stem and key in ``summary.json`` (``with_compensator``).
        label: legend text for figures.
        changes: dotted scenario keys to replace (``{"controller.type": "pd_gravity"}``).
    """

    name: str
    label: str
    changes: Mapping[str, Any] = field(default_factory=dict)


def case_data(case: str) -> dict:
    """The tables of the scenario file shipped for ``case`` (``stickslip/paper/<case>.toml``)."""
    text = importlib.resources.files(__package__).joinpath(f"{case}.toml").read_text("utf-8")
    return tomllib.loads(text)


def case_text(case: str) -> str:
    return importlib.resources.files(__package__).joinpath(f"{case}.toml").read_text("utf-8")


def case_scenario(case: str) -> Scenario:
    """The validated scenario of ``case`` (``"case1"`` or ``"case2"``), as shipped."""
    scenario = Scenario.from_dict(case_data(case))
    scenario.text = case_text(case)
    return scenario


def build(data: Mapping[str, Any], changes: Mapping[str, Any]) -> Scenario:
    """The scenario of ``data`` with ``changes`` applied (validated like a file)."""
    scenario = Scenario.from_dict(data)
    return scenario.with_values(changes) if changes else scenario


def _run(data: Mapping[str, Any], changes: Mapping[str, Any]) -> Trajectory:
    return build(data, changes).run()


def run_variants(data: Mapping[str, Any], variants: list[Variant],
                 workers: int | None = None) -> dict[str, tuple[Scenario, Trajectory]]:
    """Run every variant, in ``workers`` processes (default: one per core, at most 4).

    Every variant is built (validated) before any runs; returns name -> (scenario,
    trajectory).
    """
    scenarios = {v.name: build(data, v.changes) for v in variants}
    workers = workers or min(len(variants), os.cpu_count() or 1, 4)
    if workers <= 1:
        return {v.name: (scenarios[v.name], scenarios[v.name].run()) for v in variants}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {v.name: pool.submit(_run, data, v.changes) for v in variants}
        return {name: (scenarios[name], f.result()) for name, f in futures.items()}


def run_summary(scenario: Scenario, traj: Trajectory, keep: tuple[str, ...]) -> dict[str, Any]:
    """``summarize`` of one run (with the controller's metrics), restricted to ``keep``."""
    s = summarize(traj, scenario.controller, scenario.robot, scenario.reference)
    return {k: s[k] for k in keep if k in s}


def save_trajectories(out: Path, runs: Mapping[str, tuple[Scenario, Trajectory]],
                      names: Mapping[str, str] | None = None) -> None:
    """Each run's trajectory as ``out/<name>.npz`` (or the file name ``names`` gives)."""
    for name, (_, traj) in runs.items():
        traj.save(out / (names or {}).get(name, f"{name}.npz"))
