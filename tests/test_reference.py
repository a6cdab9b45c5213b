"""References: boundary conditions, exact derivatives, parameter errors."""

from __future__ import annotations

import numpy as np
import pytest

from stickslip.exceptions import ParameterError, UnknownNameError
from stickslip.reference import REFERENCES, Quintic, SetPoint, Sinusoid

NAMES = ("j1", "j2")


def numeric_derivatives(ref, t, h=1e-5):
    """Central differences of q and v: (dq/dt, dv/dt)."""
    lo, hi = ref.sample(t - h), ref.sample(t + h)
    return (hi.q - lo.q) / (2 * h), (hi.v - lo.v) / (2 * h)


def test_references_are_registered():
    assert {"setpoint", "quintic", "sinusoid"} <= set(REFERENCES)
    for name, cls in REFERENCES.items():
        assert cls.name == name


def test_quintic_rests_at_both_ends_and_moves_monotonically():
    ref = Quintic(2, NAMES, q_start=[0.0, 1.0], q_goal=[1.0, -0.5], t_start=0.5, move_time=2.0)
    for t, q in ((0.0, [0.0, 1.0]), (0.5, [0.0, 1.0]), (2.5, [1.0, -0.5]), (9.0, [1.0, -0.5])):
        s = ref.sample(t)
        np.testing.assert_allclose(s.q, q, atol=1e-15)
        np.testing.assert_allclose(s.v, 0.0, atol=1e-15)
        np.testing.assert_allclose(s.a, 0.0, atol=1e-12)
    mid = ref.sample(1.5)  # halfway: the midpoint, at the peak speed 15/8 * delta / T
    np.testing.assert_allclose(mid.q, [0.5, 0.25])
    np.testing.assert_allclose(mid.v, np.array([1.0, -1.5]) * 15 / 8 / 2.0)
    qs = np.array([ref.sample(t).q[0] for t in np.linspace(0, 3, 301)])
    assert np.all(np.diff(qs) >= 0)


@pytest.mark.parametrize("t", [0.7, 1.3, 2.2])
def test_quintic_derivatives_are_exact(t):
    ref = Quintic(2, NAMES, q_start=0.2, q_goal=[1.0, -0.3], t_start=0.5, move_time=2.0)
    dq, dv = numeric_derivatives(ref, t)
    s = ref.sample(t)
    np.testing.assert_allclose(s.v, dq, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(s.a, dv, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("t", [0.0, 1.1, 4.9, 7.3])
def test_sinusoid_derivatives_are_exact(t):
    ref = Sinusoid(2, NAMES, amplitude=[1.0, 0.8], frequency=[0.05, 0.3], phase=[0.0, 1.0],
                   offset=[0.1, -0.2])
    dq, dv = numeric_derivatives(ref, t)
    s = ref.sample(t)
    np.testing.assert_allclose(s.v, dq, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(s.a, dv, rtol=1e-6, atol=1e-8)


def test_sinusoid_at_0_05_hz_passes_zero_velocity_at_5_s():
    ref = Sinusoid(2, NAMES, amplitude=[1.0, 0.8], frequency=0.05)
    s = ref.sample(5.0)
    np.testing.assert_allclose(s.v, 0.0, atol=1e-15)
    np.testing.assert_allclose(s.q, [1.0, 0.8])
    assert np.all(ref.sample(0.0).v > 0) and np.all(ref.sample(6.0).v < 0)


def test_setpoint_is_constant():
    s = SetPoint(2, NAMES, q=[0.3, -0.1]).sample(12.0)
    np.testing.assert_allclose(s.q, [0.3, -0.1])
    assert not s.v.any() and not s.a.any()


@pytest.mark.parametrize("cls, values, match", [
    (Quintic, dict(q_goal=[1.0, 2.0, 3.0], move_time=1.0), "q_goal"),
    (Quintic, dict(q_goal=1.0, move_time=0.0), "move_time"),
    (Quintic, dict(q_goal=1.0), "move_time"),
    (Sinusoid, dict(amplitude=1.0, frequency=-1.0), "frequency"),
    (Sinusoid, dict(amplitude=[1.0, float("nan")], frequency=1.0), "amplitude"),
])
def test_bad_parameters_name_the_key(cls, values, match):
    with pytest.raises(ParameterError, match=match):
        cls(2, NAMES, **values)


def test_unknown_parameter_is_rejected():
    with pytest.raises(UnknownNameError, match="amplitud"):
        Sinusoid(2, NAMES, amplitud=1.0, frequency=1.0)
