"""Inputs an auditor tried as a hostile new user: each is refused with one clear line
(or handled), never a hang, a traceback or a third-party warning."""

from __future__ import annotations

import signal
from pathlib import Path

import numpy as np
import pytest

import stickslip
from stickslip.cli import main
from stickslip.exceptions import ParameterError
from stickslip.scenario import Scenario
from stickslip.simulation import SimulationOptions
from stickslip.simulation.options import RTOL_FLOOR, TIME_FLOOR

ROOT = Path(stickslip.__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "two_link_pd_gravity.toml"


def _alarm(signum, frame):
    raise TimeoutError("still running after 60 s: a hang")


@pytest.fixture
def bounded():
    """Fail instead of hanging: 60 s against the ~1 s these take."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(60)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def one_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("stickslip: error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# ------------------------------------------------------- tiny times
@pytest.mark.parametrize("value", ["1e-300", "1e-200", "1e-290", "1e-305", "1e-150"])
@pytest.mark.parametrize("key", ["duration", "dt", "output_dt", "control_dt", "max_step"])
@pytest.mark.parametrize("method", ["event", "timestep", "karnopp"])
def test_a_time_below_the_float_floor_is_refused_naming_it(method, key, value, tmp_path,
                                                            capsys, bounded):
    code = main(["run", str(EXAMPLE), "--out", str(tmp_path / "out"), "--set",
                 f'simulation.method="{method}"', "--set", f"simulation.{key}={value}"])
    line = one_error(capsys.readouterr().err)
    assert code == 2
    assert f"'{key}'" in line and "shortest time" in line, line


def test_the_time_floor_is_where_squares_lose_precision():
    info = np.finfo(float)
    assert TIME_FLOOR ** 2 * info.eps == pytest.approx(info.tiny, rel=1e-12)
    SimulationOptions(duration=2 * TIME_FLOOR, output_dt=TIME_FLOOR)  # just above: fine
    with pytest.raises(ParameterError, match="'duration'"):
        SimulationOptions(duration=TIME_FLOOR / 2)


@pytest.mark.parametrize("integrator", ["LSODA", "RK45"])
def test_an_integrator_that_does_not_advance_is_an_error_not_a_hang(integrator, bounded):
    """The root guard, below the options' floor: LSODA at T = 1e-300 returns steps that
    leave t at 0 for ever; the event method must stop and say so."""
    scenario = Scenario.from_toml(EXAMPLE)
    opts = SimulationOptions(method="event", integrator=integrator)
    object.__setattr__(opts, "duration", 1e-300)  # past the validation, on purpose
    object.__setattr__(opts, "output_dt", 1e-300)
    traj = stickslip.simulation.simulate(scenario.loop, scenario.q0, scenario.v0, opts)
    if integrator == "LSODA":
        assert not traj.success
        assert "makes no progress" in traj.message and "LSODA" in traj.message
    else:  # an explicit Runge-Kutta steps to T (the guard must not fire on progress)
        assert traj.success, traj.message


@pytest.mark.parametrize("rtol", ["1e-300", "1e-15"])
def test_an_rtol_below_what_the_integrators_meet_is_refused(rtol, tmp_path, capsys):
    code = main(["run", str(EXAMPLE), "--out", str(tmp_path / "out"),
                 "--set", f"simulation.rtol={rtol}"])
    line = one_error(capsys.readouterr().err)
    assert code == 2 and "'rtol'" in line and f"{RTOL_FLOOR:.3g}" in line, line
