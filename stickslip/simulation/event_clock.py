"""The ``event`` method's clock: the recording and control instants of a run, made one
at a time, and where an event function crosses zero within one integrator step."""

from __future__ import annotations

import math

from scipy.optimize import brentq


class SampleTimes:
    """The recording times ``0, h, 2h, ... <= T`` (and ``T`` if not a multiple), made on
    demand: a long run at a small ``output_dt`` allocates none of them up front."""

    def __init__(self, T: float, h: float) -> None:
        n = max(1, round(T / h))
        self.last = n
        self.stop = n * h  # as numpy.linspace(0, n h, n + 1) spaces them, end included
        self.step = self.stop / n
        self.n = n if self.stop <= T * (1 + 1e-12) else n - 1
        self.tail = self[self.n] < T * (1 - 1e-12)  # duration not a multiple of h
        self.T = T

    def __len__(self) -> int:
        return self.n + 1 + int(self.tail)

    def __getitem__(self, k: int) -> float:
        if k > self.n:
            return self.T
        return self.stop if k == self.last else k * self.step


class ControlTimes:
    """The zero-order hold's sampling instants ``h, 2h, ...`` up to ``T``, one at a time."""

    def __init__(self, T: float, h: float) -> None:
        self.h, self.n, self.k = h, math.ceil(T / h - 1e-9), 1

    def next_after(self, t: float) -> float:
        """The first instant after ``t`` (``inf`` past the last)."""
        k = self.k
        while k <= self.n and k * self.h <= t + 1e-15:
            k += 1
        return k * self.h if k <= self.n else math.inf

    def reached(self, t: float) -> bool:
        """Whether ``t`` reached the next instant; consume every instant reached."""
        hit = False
        while self.k <= self.n and t >= self.k * self.h - 1e-15:
            self.k += 1
            hit = True
        return hit


def terminal(fn, kind=("diverged", -1)):
    """Mark an event function: it fires when it goes from >= 0 to < 0."""
    fn.kind = kind
    return fn


def root_in_step(event, dense, t_old: float, t_new: float) -> float:
    """Where ``event`` crosses zero within one step, on the step's dense output."""
    g_a = event(t_old, dense(t_old))
    g_b = event(t_new, dense(t_new))
    if g_a < 0.0:  # the interpolant starts past zero: the event is at the step's start
        return t_old
    if g_b >= 0.0:
        return t_new
    return float(brentq(lambda s: event(s, dense(s)), t_old, t_new, xtol=1e-15, rtol=1e-15))
