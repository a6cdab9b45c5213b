"""Run metrics on synthetic trajectories with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from stickslip import Trajectory, metrics, summarize
from stickslip.results import Event


def make_traj(t, q, tau=None, q_ref=None, v=None, events=(), stuck=None):
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float).reshape(len(t), -1)
    zeros = np.zeros_like(q)
    return Trajectory(
        t=t, q=q, v=zeros if v is None else np.asarray(v, dtype=float).reshape(q.shape),
        tau=zeros if tau is None else np.asarray(tau, dtype=float).reshape(q.shape),
        tau_friction=zeros, stuck=np.zeros(q.shape, bool) if stuck is None else stuck,
        q_ref=zeros if q_ref is None else np.asarray(q_ref, dtype=float).reshape(q.shape),
        v_ref=zeros, events=list(events), joint_names=tuple(f"j{i}" for i in range(q.shape[1])),
        method="event")


T = np.linspace(0.0, 10.0, 10001)


def test_rms_and_final_error_of_a_sine():
    traj = make_traj(T, np.c_[0.3 * np.sin(2 * np.pi * T), np.full_like(T, 0.2)],
                     q_ref=np.c_[np.zeros_like(T), np.full_like(T, 0.1)])
    np.testing.assert_allclose(metrics.rms_error(traj), [0.3 / np.sqrt(2), 0.1], rtol=1e-6)
    np.testing.assert_allclose(metrics.final_error(traj), [0.0, 0.1], atol=1e-12)
    np.testing.assert_allclose(metrics.rms_error(traj, t_from=5.0), [0.3 / np.sqrt(2), 0.1],
                               rtol=1e-5)


def test_settling_time_of_an_exponential():
    tau_c = 0.5
    traj = make_traj(T, np.exp(-T / tau_c))
    # 2 % of the peak error 1.0 is reached at tau_c ln 50
    assert metrics.settling_time(traj)[0] == pytest.approx(tau_c * np.log(50), abs=2e-3)
    assert metrics.settling_time(traj, band=0.1)[0] == pytest.approx(tau_c * np.log(10), abs=2e-3)
    assert metrics.settling_time(traj, band=1e-9) == [None]  # exp(-20) > 1e-9: not settled
    assert metrics.settling_time(traj, band=2.0) == [0.0]


def test_torque_smoothness_sine_versus_square_wave():
    f = 0.5  # Hz: 10 s hold 5 periods, 10 extrema
    sine = 2.0 * np.sin(2 * np.pi * f * T)
    square = 2.0 * np.sign(np.sin(2 * np.pi * 50 * T + 0.1))  # chatters at 50 Hz
    traj = make_traj(T, np.zeros((len(T), 2)), tau=np.c_[sine, square])
    counts = metrics.chattering_count(traj)
    assert counts[0] == 10  # the rate reverses at each extremum of the sine
    assert counts[1] >= 2 * 50 * 10 - 2  # every switch
    tv = metrics.torque_total_variation(traj)
    assert tv[0] == pytest.approx(4 * 2.0 * f * 10, rel=1e-4)  # 4 A per period, f T periods
    rate = metrics.max_torque_rate(traj)
    assert rate[0] == pytest.approx(2.0 * 2 * np.pi * f, rel=1e-4)
    assert rate[1] == pytest.approx(4.0 / 1e-3)  # a jump of 2A within one sample
    effort = metrics.control_effort(traj)
    assert effort == pytest.approx([4.0 * 10 / 2, 4.0 * 10], rel=1e-3)


def test_chattering_count_ignores_increments_below_tolerance():
    noise = 1e-9 * np.random.default_rng(0).standard_normal(len(T))
    traj = make_traj(T, np.zeros_like(T), tau=1.0 + noise)
    assert metrics.chattering_count(traj)[0] == 0
    assert metrics.chattering_count(traj, tol=0.0)[0] > 1000


def test_event_counts_and_stick_time():
    events = [Event(0.5, 0, "reverse"), Event(1.0, 1, "stick"), Event(2.0, 1, "slip"),
              Event(3.0, 1, "stick"), Event(3.5, 0, "stick")]
    stuck = np.zeros((len(T), 2), bool)
    stuck[T >= 3.0, 1] = True
    stuck[T >= 3.5, 0] = True
    traj = make_traj(T, np.zeros((len(T), 2)), events=events, stuck=stuck)
    assert metrics.event_counts(traj) == {"stick": [1, 2], "slip": [0, 1], "reverse": [1, 0]}
    assert metrics.stick_time(traj) == [3.5, 3.0]


def test_summary_holds_the_metrics_and_is_json_ready():
    import json

    traj = make_traj(T, np.exp(-T), tau=np.sin(T))
    summary = summarize(traj)
    for key in ("rms_error", "settling_time", "max_torque_rate", "torque_total_variation",
                "chattering_count", "control_effort", "event_counts"):
        assert key in summary
    json.dumps(summary)
    assert "regulator" not in summary and "sliding" not in summary


def test_largest_rise():
    assert metrics.largest_rise([3.0, 2.0, 2.0, 1.0]) == 0.0
    assert metrics.largest_rise([3.0, 2.0, 2.5, 1.0]) == pytest.approx(0.5)
    assert metrics.largest_rise([1.0]) == 0.0
