"""The stick/slip resolution: coupled holding torque and the box-constrained friction solve."""

from __future__ import annotations

import itertools

import numpy as np

from stickslip.simulation import held_dynamics, solve_box_lcp


def brute_force_box(W, c, bound):
    """Enumerate every active set; the one satisfying all conditions is the solution."""
    n = len(c)
    for states in itertools.product((-1, 0, 1), repeat=n):
        states = np.array(states)
        f = states * bound.astype(float)
        free = states == 0
        if free.any():
            f[free] = np.linalg.solve(W[np.ix_(free, free)],
                                      -(c[free] + W[np.ix_(free, ~free)] @ f[~free]))
        w = W @ f + c
        if np.all(np.abs(f[free]) <= bound[free] + 1e-12) and np.all(w[~free] * states[~free]
                                                                      <= 1e-12):
            return f
    raise AssertionError("no solution found")


def test_box_lcp_matches_enumeration(rng):
    for _ in range(200):
        n = rng.integers(1, 5)
        A = rng.normal(size=(n, n))
        W = A @ A.T + 0.1 * np.eye(n)
        c = rng.normal(size=n)
        bound = rng.uniform(0.0, 1.5, n)
        f, w, held = solve_box_lcp(W, c, bound)
        np.testing.assert_allclose(f, brute_force_box(W, c, bound), atol=1e-9)
        assert np.all(np.abs(f) <= bound + 1e-15)
        np.testing.assert_array_equal(w[held], 0.0)  # held joints end exactly at rest
        np.testing.assert_allclose(w, np.where(held, 0.0, W @ f + c), atol=1e-12)


def test_held_dynamics_satisfies_the_equations_of_motion(rng):
    n = 4
    A = rng.normal(size=(n, n))
    M = A @ A.T + np.eye(n)
    b = rng.normal(size=n)
    stuck = np.array([True, False, True, False])
    a, hold = held_dynamics(M, b, stuck)
    np.testing.assert_array_equal(a[stuck], 0.0)
    np.testing.assert_allclose(M @ a, b + hold, atol=1e-12)
