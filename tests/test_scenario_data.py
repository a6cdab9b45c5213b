"""Scenarios are data: loading runs nothing, and derived scenarios reuse what they can."""

import numpy as np
import tomllib

import stickslip.identification.gravity as gravity_module
from stickslip import Scenario

SCENARIO = """
[robot]
name = "cai_song_2link"

[friction]
model = "coulomb"
a = [1.0, 0.75]

[controller]
type = "pd_gravity"
kp = [41.9, 40.1]
kv = 10.0
gravity = "estimated"
gravity_estimation = { resolution = 1e-3, n_configs = 3, seed = 1 }

[simulation]
duration = 0.05
"""


def _counting(monkeypatch):
    """Count the calls of estimate_gravity (each one runs the breakaway experiments)."""
    calls = []
    real = gravity_module.estimate_gravity

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr("stickslip.identification.on_demand.estimate_gravity", counted)
    return calls


def test_loading_runs_no_experiment_and_the_first_run_builds_the_estimate(monkeypatch):
    calls = _counting(monkeypatch)
    scenario = Scenario.from_dict(tomllib.loads(SCENARIO))
    assert calls == [] and not scenario.controller.gravity_model.built
    traj = scenario.run()
    assert traj.success and calls == [1] and scenario.controller.gravity_model.built
    q = np.array([0.3, 0.2])
    est = scenario.controller.gravity_model
    np.testing.assert_allclose(est.G(q), scenario.robot.G(q), atol=est.error_bound(q).max())


def test_with_values_reuses_the_estimate_only_while_its_inputs_are_unchanged(monkeypatch):
    calls = _counting(monkeypatch)
    scenario = Scenario.from_dict(tomllib.loads(SCENARIO))
    scenario.run()
    same = scenario.with_values({"controller.kp": 30.0, "simulation.duration": 0.02})
    same.run()
    assert calls == [1]
    assert same.controller.gravity_model.estimate is scenario.controller.gravity_model.estimate
    other = scenario.with_values({"friction.a": [1.1, 0.8]})
    assert not other.controller.gravity_model.built
    other.run()
    assert calls == [1, 1]
    assert other.controller.gravity_model.estimate is not scenario.controller.gravity_model.estimate
