"""A designed regulator fits the sampled-control limit the simulation's guard applies."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from stickslip.controllers.regulator import design_regulator
from stickslip.identification.design import (
    DT_MIN,
    alpha_fits,
    dt_ladder,
    guard_messages,
    regulator_step,
)

MASS = 1.0  # [kg] the slider of robots/slider_1dof.urdf
OMEGA = 10.0  # [rad/s]
TAU_MAX = 1.0  # [N]


def _slider(q_max: float, kv: float = 2 * MASS * OMEGA) -> tuple[str, dict]:
    """A regulator designed as ``design_scenario`` does, on the 1 kg slider, and its
    scenario without the [simulation] method."""
    params = design_regulator(q_max, [TAU_MAX], [MASS * OMEGA**2], [kv], eps=[TAU_MAX / 2])
    text = "\n".join([
        "[robot]", 'name = "slider_1dof"', "", "[friction]", 'model = "coulomb"',
        f"tau_max = {TAU_MAX}", f"a = {0.8 * TAU_MAX}", "", "[controller]",
        'type = "cai_song_regulator"',
        *(f"{k} = [{float(v[0])!r}]" for k, v in params.items()),
        "", "[reference]", "q = [0.1]", "", "[initial]", "q = [0.0]", "",
        "[simulation]", "duration = 1"])
    return text, params


def test_the_ladder_starts_at_the_requested_step_and_stays_round():
    assert dt_ladder(1e-3)[:4] == pytest.approx([1e-3, 5e-4, 2e-4, 1e-4])
    assert dt_ladder(3e-4)[:2] == pytest.approx([3e-4, 2e-4])
    assert min(dt_ladder(1e-3)) == pytest.approx(DT_MIN)


def test_a_naive_design_the_guard_refuses_gets_the_largest_step_it_accepts(tmp_path):
    # q_max = 1e-5 m: Eq. (8) asks alpha = ln 5 / 2e-5 = 8.0e4 1/m, above the sampled
    # limit (2 kv/dt - kp)/tau_ms = 2.7e4 at dt = 1e-3 s
    text, params = _slider(1e-5)
    fits, limit = alpha_fits(params, 1e-3, 0.2)
    assert not fits and params["alpha"][0] > limit[0]
    naive = guard_messages(text + '\nmethod = "timestep"\ndt = 1e-3\n', tmp_path)
    assert any("unstable" in m for m in naive), naive  # the toolkit's guard fires on it
    with pytest.warns(UserWarning, match=r"dt = 0\.0002 s instead of the requested"):
        design = regulator_step(text, params, 1e-3, 0.2, tmp_path, ("slider",))
    record = design.record
    assert record["method"] == "timestep" and record["dt"] == pytest.approx(2e-4)
    assert 1.2 * record["alpha"][0] <= record["alpha_limit"][0]
    assert not alpha_fits(params, 5e-4, 0.2)[0]  # the next larger round step does not fit
    assert record["guard_messages"] == [] and guard_messages(design.text, tmp_path) == []
    assert 'dt = 0.0002' in design.text and "slider" in record["why"]


def test_a_design_that_fits_keeps_the_requested_step(tmp_path):
    text, params = _slider(1e-2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing to say
        design = regulator_step(text, params, 1e-3, 0.2, tmp_path, ("slider",))
    assert design.record["dt"] == 1e-3 and design.record["method"] == "timestep"


def test_no_round_step_fits_so_the_event_method_is_chosen_and_said(tmp_path):
    # alpha = 8.0e8: even dt = 1e-5 s resolves only ~2.7e6
    text, params = _slider(1e-9)
    with pytest.warns(UserWarning, match="method 'event'"):
        design = regulator_step(text, params, 1e-3, 0.2, tmp_path, ("slider",))
    assert design.record["method"] == "event" and design.record["dt"] is None
    assert "event" in design.record["why"] and design.record["guard_messages"] == []
    assert 'method = "event"' in design.text
    assert np.all(np.asarray(design.record["alpha_limit_at_requested_dt"])
                  < np.asarray(design.record["alpha"]))


def test_a_step_the_step_guard_refuses_is_not_kept_though_alpha_fits(tmp_path):
    # kv = 2500 N·s/m on 1 kg: alpha fits at 1e-3 s, but kv dt = 2.5 > 2 m (Jury's other
    # condition, the step guard's): the first step it accepts is 5e-4 s
    text, params = _slider(1e-2, kv=2500.0)
    assert alpha_fits(params, 1e-3, 0.2)[0]
    with pytest.warns(UserWarning, match="a guard warns"):
        design = regulator_step(text, params, 1e-3, 0.2, tmp_path, ("slider",))
    assert design.record["dt"] == pytest.approx(5e-4)
    assert design.record["guard_messages"] == []
