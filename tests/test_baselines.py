"""The baseline controllers: each against the behaviour that defines it."""

from __future__ import annotations

import numpy as np
import pytest

from stickslip import ClosedLoop, Robot, Scenario, SetPoint, SimulationOptions, simulate
from stickslip.controllers import CONTROLLERS, make_controller
from stickslip.exceptions import ParameterError, SimulationError
from stickslip.friction import make_friction
from stickslip.reference import Reference, RefSample

CASE1_FRICTION = dict(tau_max=[1.0, 0.75], tau_a=[0.5, 0.325], qdot0=10.0, k_v=5.0)


def loop_for(robot, friction, controller, reference=None, model=None):
    controller.bind(robot, model)
    reference = reference or SetPoint(robot.nv, robot.joint_names, q=0.0)
    return ClosedLoop(robot, friction, controller, reference)


class Sines(Reference):
    """q_d = 0.1 + 0.4 sin(w_i t), w_i = 1.3 i: a smooth test trajectory with its a_d."""

    name = "test_sines"

    def sample(self, t: float) -> RefSample:
        w = 1.3 * np.arange(1, self.nv + 1)
        return RefSample(0.1 + 0.4 * np.sin(w * t), 0.4 * w * np.cos(w * t),
                         -0.4 * w * w * np.sin(w * t))


def test_every_baseline_is_registered_and_states_its_equation():
    for name in ("pd", "pd_gravity", "pid", "computed_torque", "bang_bang",
                 "friction_feedforward", "cai_song_regulator"):
        cls = CONTROLLERS[name]
        assert cls.name == name and "tau" in cls.__doc__


# ----------------------------------------------------------------------- pid
def test_pid_removes_the_gravity_offset_that_pd_leaves():
    robot = Robot.load("pendulum_1dof")
    opts = SimulationOptions(duration=10.0, output_dt=0.01)
    finals = {}
    for name, gains in (("pd", {}), ("pid", {"ki": 20.0})):
        ctrl = make_controller(name, kp=20.0, kv=4.0, **gains)
        traj = simulate(loop_for(robot, make_friction("none", robot), ctrl), [0.3], [0.0], opts)
        finals[name] = traj.q[-1, 0]
    # PD settles where kp e balances gravity: 20 e = -m g l cos(e) = -4.905 cos(e).
    assert finals["pd"] == pytest.approx(-0.2383, abs=1e-3)
    assert abs(finals["pid"]) < 1e-5


def test_pid_hunts_under_stiction_where_pd_sticks_once():
    robot = Robot.load("slider_1dof")
    friction = make_friction("coulomb", robot, a=0.1, tau_max=0.3)
    opts = SimulationOptions(duration=20.0, output_dt=0.01)
    pid = simulate(loop_for(robot, friction, make_controller("pid", kp=4.0, kv=2.0, ki=4.0)),
                   [0.3], [0.0], opts)
    sticks = [e.t for e in pid.events if e.kind == "stick"]
    slips = [e.t for e in pid.events if e.kind == "slip"]
    assert len(sticks) >= 4 and len(slips) >= len(sticks) - 1
    where = np.interp(sticks, pid.t, pid.q[:, 0])
    # A limit cycle: it sticks off target on alternating sides with a steady amplitude.
    assert np.all(np.sign(where[1:]) == -np.sign(where[:-1]))
    np.testing.assert_allclose(np.abs(where[-3:]), np.abs(where[-1]), rtol=0.02)
    assert np.abs(where[-1]) > 0.01
    pd = simulate(loop_for(robot, friction, make_controller("pd", kp=4.0, kv=2.0)),
                  [0.3], [0.0], opts)
    assert [e.kind for e in pd.events][-1] == "stick" and pd.stuck[-1, 0]
    assert abs(pd.q[-1, 0]) > 0.01  # PD keeps its stiction offset for good


@pytest.mark.parametrize("method", ["event", "timestep", "karnopp"])
@pytest.mark.parametrize("i_max", [None, 0.3])
def test_every_method_integrates_the_pid_state(method, i_max):
    """A joint held by a large stiction: e is constant, so ki z = ki e t exactly."""
    robot = Robot.load("slider_1dof")
    friction = make_friction("coulomb", robot, a=0.1, tau_max=100.0)
    ctrl = make_controller("pid", kp=1.0, kv=0.0, ki=2.0, i_max=i_max)
    e0, dt = 0.5, 1e-3
    traj = simulate(loop_for(robot, friction, ctrl), [e0], [0.0],
                    SimulationOptions(duration=1.0, method=method, dt=dt))
    assert traj.stuck.all()
    # timestep records at t_k the torque applied over the step before it
    t_applied = traj.t - (dt if method == "timestep" else 0.0)
    integral = 2.0 * e0 * np.maximum(t_applied, 0.0)
    if i_max is not None:
        integral = np.minimum(integral, i_max)
    # RK4 steps across the clamp's switch once, with an error below one step of ki e dt
    atol = 2.0 * e0 * dt if method == "karnopp" and i_max is not None else 1e-9
    np.testing.assert_allclose(traj.tau[1:, 0], -e0 - integral[1:], atol=atol)


def test_pid_parameters_are_checked():
    with pytest.raises(ParameterError, match="'ki'"):
        make_controller("pid", kp=1.0, kv=1.0, ki=-1.0)
    with pytest.raises(ParameterError, match="'i_max'"):
        make_controller("pid", kp=1.0, kv=1.0, ki=1.0, i_max=-0.5)


# ------------------------------------------------------------ computed torque
@pytest.mark.parametrize("name", ["cai_song_2link", "ur5"])
def test_computed_torque_gives_linear_error_dynamics_with_an_exact_model(name):
    """No friction, exact model: e'' + 2w e' + w^2 e = 0 per joint, on any arm."""
    robot = Robot.load(name)
    w = 5.0
    ctrl = make_controller("computed_torque", kp=w * w, kv=2.0 * w)
    ref = Sines(robot.nv, robot.joint_names)
    loop = loop_for(robot, make_friction("none", robot), ctrl, ref)
    start = ref.sample(0.0)
    opts = SimulationOptions(duration=2.0, output_dt=0.01)
    exact = simulate(loop, start.q, start.v, opts)
    assert np.max(np.abs(exact.q - exact.q_ref)) < 1e-7
    e0 = 0.05
    offset = simulate(loop, start.q + e0, start.v, opts)
    analytic = e0 * (1.0 + w * offset.t) * np.exp(-w * offset.t)
    np.testing.assert_allclose(offset.q - offset.q_ref, np.outer(analytic, np.ones(robot.nv)),
                               atol=1e-7)


def test_computed_torque_uses_its_nominal_model_and_gravity_model():
    robot = Robot.load("cai_song_2link")
    ref = Sines(robot.nv, robot.joint_names)
    start = ref.sample(0.0)
    opts = SimulationOptions(duration=2.0, output_dt=0.01)

    def worst_error(model=None, gravity_model=None):
        ctrl = make_controller("computed_torque", kp=25.0, kv=10.0)
        ctrl.gravity_model = gravity_model
        loop = loop_for(robot, make_friction("none", robot), ctrl, ref, model)
        traj = simulate(loop, start.q, start.v, opts)
        return np.max(np.abs(traj.q - traj.q_ref))

    class Scaled:
        def __init__(self, k):
            self.k = k

        def G(self, q):
            return self.k * robot.G(q)

    assert worst_error(gravity_model=Scaled(1.0)) < 1e-7
    assert worst_error(gravity_model=Scaled(1.1)) > 1e-3
    assert worst_error(model=robot.with_joint_masses([6.0, 3.0])) > 1e-3


# ----------------------------------------------------------------- bang-bang
def test_bang_bang_reaches_the_target_but_its_torque_switches():
    robot = Robot.load("cai_song_2link")
    friction = make_friction("exponential_viscous", robot, **CASE1_FRICTION)
    gains = dict(kp=[41.9, 40.1], kv=10.0)
    tau_max, eps = np.array([1.0, 0.75]), np.array([0.04, 0.02])
    opts = SimulationOptions(duration=3.0, method="timestep", dt=1e-3)
    bb = simulate(loop_for(robot, friction, make_controller(
        "bang_bang", eps=eps, tau_max=tau_max, **gains)), [1.0, 0.65], [0.0, 0.0], opts)
    pd = simulate(loop_for(robot, friction, make_controller("pd_gravity", **gains)),
                  [1.0, 0.65], [0.0, 0.0], opts)
    assert np.all(np.abs(bb.q[-1]) < 1e-6)
    assert np.max(np.abs(pd.q[-1])) > 1e-3  # PD + gravity sticks short of the target
    tail = bb.t > 2.5
    relay = bb.tau[tail] - np.array([robot.G(q) for q in bb.q[tail]])
    assert np.all(np.ptp(relay, axis=0) > 1.9 * (tau_max + eps))  # switches by 2 tau_ms
    flips = np.sum(np.diff(np.sign(relay), axis=0) != 0, axis=0)
    assert np.all(flips >= 20)


def test_bang_bang_needs_sampled_control_in_the_event_method():
    robot = Robot.load("pendulum_1dof")
    ctrl = make_controller("bang_bang", kp=10.0, kv=2.0, eps=0.05, tau_max=0.3)
    loop = loop_for(robot, make_friction("coulomb", robot, a=0.3), ctrl)
    with pytest.raises(SimulationError, match="control_dt"):
        simulate(loop, [0.3], [0.0], SimulationOptions(duration=0.5))
    traj = simulate(loop, [0.3], [0.0], SimulationOptions(duration=0.5, control_dt=1e-3))
    assert traj.success and traj.control == "sampled"


# ------------------------------------------------------- friction feedforward
PENDULUM_FRICTION = {"model": "coulomb_viscous", "a": 0.3, "b": 0.05}


def _pendulum_run(friction_spec, controller="friction_feedforward", plant=PENDULUM_FRICTION):
    robot = Robot.load("pendulum_1dof")
    plant_friction = make_friction(plant["model"], robot,
                                   **{k: v for k, v in plant.items() if k != "model"})
    extra = {} if friction_spec is None else {"friction": friction_spec}
    # Overdamped (zeta = 1.26): from rest the frictionless loop never stops before q_d.
    ctrl = make_controller(controller, kp=10.0, kv=4.0, **extra)
    return simulate(loop_for(robot, plant_friction, ctrl), [0.5], [0.0],
                    SimulationOptions(duration=4.0, output_dt=0.01))


def test_friction_feedforward_with_the_true_model_cancels_friction():
    frictionless = _pendulum_run(None, "pd_gravity", plant={"model": "none"})
    cancelled = _pendulum_run(PENDULUM_FRICTION)
    uncompensated = _pendulum_run(None, "pd_gravity")
    np.testing.assert_allclose(cancelled.q, frictionless.q, atol=1e-6)
    assert abs(uncompensated.q[-1, 0]) > 0.02  # PD + gravity sticks at |kp e| <= a


def test_friction_feedforward_with_a_wrong_model_leaves_an_error():
    frictionless = _pendulum_run(None, "pd_gravity", plant={"model": "none"})
    half = _pendulum_run({"model": "coulomb_viscous", "a": 0.15, "b": 0.025})
    # The uncancelled Coulomb 0.15 N·m stops the joint where kp |e| ~ 0.15.
    assert abs(half.q[-1, 0]) > 0.5 * 0.15 / 10.0
    assert abs(half.q[-1, 0]) > 100 * abs(frictionless.q[-1, 0])


def test_friction_feedforward_desired_velocity_helps_tracking():
    robot = Robot.load("slider_1dof")
    plant = make_friction("coulomb", robot, a=2.0)
    ref = Sines(1, robot.joint_names)
    start = ref.sample(0.0)
    errors = {}
    for name, extra in (("pd_gravity", {}),
                        ("friction_feedforward", {"friction": {"model": "coulomb", "a": 2.0},
                                                  "velocity": "desired"})):
        ctrl = make_controller(name, kp=50.0, kv=10.0, **extra)
        traj = simulate(loop_for(robot, plant, ctrl, ref), start.q, start.v,
                        SimulationOptions(duration=3.0, output_dt=0.01))
        errors[name] = np.sqrt(np.mean((traj.q - traj.q_ref) ** 2))
    assert errors["friction_feedforward"] < 0.5 * errors["pd_gravity"]


def test_friction_feedforward_validates_its_model():
    with pytest.raises(ParameterError, match="'friction'.*missing required parameter 'a'"):
        make_controller("friction_feedforward", kp=1.0, kv=1.0, friction={"model": "coulomb"})
    with pytest.raises(ParameterError, match="needs 'model'"):
        make_controller("friction_feedforward", kp=1.0, kv=1.0, friction={"a": 1.0})
    with pytest.raises(ParameterError, match="internal state"):
        make_controller("friction_feedforward", kp=1.0, kv=1.0,
                        friction={"model": "lugre", "a": 0.1, "tau_max": 0.2})
    with pytest.raises(ParameterError, match="'velocity'"):
        make_controller("friction_feedforward", kp=1.0, kv=1.0, velocity="fast",
                        friction={"model": "coulomb", "a": 1.0})
    ctrl = make_controller("friction_feedforward", kp=1.0, kv=1.0,
                           friction={"model": "coulomb", "a": [1.0, 2.0, 3.0]})
    with pytest.raises(ParameterError, match="3 values but the robot has nv = 2"):
        ctrl.bind(Robot.load("cai_song_2link"))


SCENARIO = """
[robot]
name = "pendulum_1dof"

[friction]
model = "coulomb_viscous"
a = 0.3
b = 0.05

[controller]
type = "friction_feedforward"
kp = 10.0
kv = 4.0
{friction}

[initial]
q = [0.5]

[simulation]
duration = 1.0
"""


def test_friction_feedforward_from_a_scenario(tmp_path):
    plant = Scenario.from_dict(_toml(SCENARIO.format(friction='friction = "plant"')))
    assert plant.controller.friction_model is plant.friction
    table = Scenario.from_dict(_toml(SCENARIO.format(
        friction='[controller.friction]\nmodel = "coulomb"\na = 0.2')))
    assert table.controller.friction_model.name == "coulomb"
    np.testing.assert_array_equal(table.controller.friction_model.p.a, 0.2)
    assert Scenario.from_dict(_toml(table.to_toml())).controller.friction_model.name == "coulomb"
    with pytest.raises(ParameterError, match=r"\[controller\].*'friction'.*'tau_max'"):
        Scenario.from_dict(_toml(SCENARIO.format(
            friction='friction = { model = "coulomb", a = 0.2, tau_max = 0.1 }')))


def _toml(text: str) -> dict:
    import tomllib

    return tomllib.loads(text)
