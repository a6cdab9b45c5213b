"""Identification from logs: synthetic logs simulated by the toolkit give back the friction."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from stickslip import ClosedLoop, Robot, SimulationOptions, Sinusoid, make_controller, \
    make_friction, simulate
from stickslip.cli import main
from stickslip.exceptions import LogError
from stickslip.identification.identify import identify
from stickslip.identification.logs import JointLog, read_log

NOISE, OFFSET = 0.01, 0.05  # torque sensor noise [N·m] and offset [N·m] added to the log

# true model, its parameters, the parameters the fit must return within 5 %, and whether
# the breakaway estimate from the rests must be within 5 % (measured: 0.4 % for a stiction
# jump; about 12 % high when friction falls smoothly from tau_max and the joint creeps away
# slower than the rest detection sees; Stribeck's curve then gives tau_max within 5 %)
CASES = {
    "coulomb_viscous": (dict(a=0.5, b=0.3, tau_max=0.8), ("a", "b"), True),
    "stribeck": (dict(a=0.5, tau_max=0.8, qdot_s=0.05, b=0.3), ("a", "b", "tau_max"), False),
    "exponential_viscous": (dict(tau_max=0.8, tau_a=0.3, qdot0=0.05, k_v=0.3), ("k_v",), False),
}


def _synthetic_log(model: str, params: dict, seed: int) -> JointLog:
    robot = Robot.load("slider_1dof")
    loop = ClosedLoop(robot, make_friction(model, robot, **params),
                      make_controller("pd", kp=8.0, kv=1.0),
                      Sinusoid(1, robot.joint_names, amplitude=0.4, frequency=0.3))
    traj = simulate(loop, [0.0], [0.0], SimulationOptions(duration=20.0, method="timestep",
                                                          dt=1e-3))
    assert traj.success
    rng = np.random.default_rng(seed)
    tau = traj.tau + OFFSET + NOISE * rng.standard_normal(traj.tau.shape)
    return JointLog(traj.t, traj.q.copy(), None, tau, robot.joint_names, source="synthetic")


@pytest.mark.parametrize("model", sorted(CASES))
def test_synthetic_log_gives_back_the_friction(model):
    params, checked, rests_exact = CASES[model]
    log = _synthetic_log(model, params, seed=3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = identify(log, "slider_1dof", models=(model, "coulomb_viscous"), window=0.03)
    fit = res.fits["slide"][model]
    for key in checked:
        assert fit.params[key] == pytest.approx(params[key], rel=0.05), key
    assert fit.offset == pytest.approx(OFFSET, abs=0.2 * OFFSET)
    # the breakaway torque from the log's rests (stick-to-slip transitions)
    brk = res.breakaway["slide"]
    assert brk.method == "rests"
    if rests_exact:
        assert brk.tau_max == pytest.approx(params["tau_max"], rel=0.05)
    else:
        assert 0.95 * params["tau_max"] <= brk.tau_max <= 1.2 * params["tau_max"]
    if model == "exponential_viscous":  # the level at speed is identifiable
        level = fit.params["tau_max"] - fit.params["tau_a"]
        assert level == pytest.approx(params["tau_max"] - params["tau_a"], rel=0.05)
    # the filtered residual noise is below the sensor's; a right model reaches it
    assert fit.holdout_rms <= NOISE
    assert res.frictions[model].tau_slip(np.zeros(1), np.array([0.5])).shape == (1,)


def _write(tmp_path, text):
    path = tmp_path / "log.csv"
    path.write_text(text)
    return path


def _rows(n, t=None, v=None, tau=None):
    t = np.arange(n) * 1e-3 if t is None else t
    q = np.sin(t * 10)
    v = 10 * np.cos(t * 10) if v is None else v
    tau = np.sign(v) if tau is None else tau
    lines = ["t, q_j1, v_j1, tau_j1"] + [f"{a},{b},{c},{d}" for a, b, c, d in zip(t, q, v, tau)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("case, words", [
    ("nan", "not finite"), ("time", "does not increase"), ("few", "at least"),
    ("still", "never moves"), ("missing", "tau_j1"),
])
def test_bad_logs_give_one_line_and_exit_2(tmp_path, capsys, case, words):
    n = 200
    t = np.arange(n) * 1e-3
    if case == "nan":
        v = 10 * np.cos(t * 10)
        v[50] = np.nan
        text = _rows(n, v=v)
    elif case == "time":
        t[100] = t[99]
        text = _rows(n, t=t)
    elif case == "few":
        text = _rows(10)
    elif case == "still":
        text = "t, q_j1, v_j1, tau_j1\n" + "".join(f"{x},0.3,0,0.1\n" for x in t)
    else:
        text = "t, q_j1, v_j1\n" + "".join(f"{x},{x},1\n" for x in t)
    path = _write(tmp_path, text)
    with pytest.raises(LogError, match=words):
        read_log(path)
    assert main(["identify", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
