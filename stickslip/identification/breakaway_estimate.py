"""The breakaway torque ``tau_max`` (Eq. 3's bound) estimated from a log's slow parts.

While a joint sticks its residual torque ``r - c`` (offset removed) is the holding
torque, ``|r - c| <= tau_max`` (Eq. 3); it reaches ``tau_max`` at the instant the joint
breaks away. So each rest of the log that ends in motion gives one estimate: the peak of
``sgn(v_after) (r - c)`` over the rest. With several rests the estimate is their median
and its uncertainty the spread of the peaks over ``sqrt(n)`` plus the residual's noise.

An exciting trajectory rarely rests (DESIGN.md); without rests the estimate falls back to
the upper envelope of ``|r - c|`` among the slowest samples (its 95th percentile), a
lower bound on ``tau_max`` for a model whose friction drops with speed. ``method`` says
which was used; a separate breakaway experiment (:mod:`.breakaway`) is the remedy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_REST = 0.01  # [s] shortest rest that counts as a stick phase
# A rest seen through a symmetric filter of n samples ends up to n/2 samples before the
# joint really breaks away (the filtered velocity rises early): the torque ramp over n/2
# samples is part of the uncertainty; the line is evaluated LEAD * n samples past the end.
LEAD = 0.0
A_STILL = 0.1  # [rad/s^2] largest acceleration at rest (a reversal accelerates through v = 0)


@dataclass(frozen=True)
class BreakawayEstimate:
    """Attributes:
        tau_max: estimated breakaway torque [N·m].
        std: its standard uncertainty [N·m].
        method: ``"rests"`` (stick-to-slip transitions) or ``"envelope"`` (no rests).
        n: number of rests (or of slow samples for the envelope).
        v_still: the speed below which a sample counted as at rest [rad/s].
    """

    tau_max: float
    std: float
    method: str
    n: int
    v_still: float

    def as_dict(self) -> dict:
        return dict(tau_max=self.tau_max, std=self.std, method=self.method, n=self.n,
                    v_still=self.v_still)


def estimate_breakaway(v: np.ndarray, a: np.ndarray, r: np.ndarray, offset: float,
                       dt: float, v_still: float, noise: float,
                       r_rest: np.ndarray | None = None, n_tail: int = 1) -> BreakawayEstimate:
    """Estimate one joint's ``tau_max`` from its (filtered) velocity and residual torque.

    Args:
        v: velocity [rad/s], shape (N,).
        a: acceleration [rad/s^2], shape (N,): a rest also needs ``|a| < A_STILL``, so
            that a velocity reversal (v passes through zero while the joint accelerates)
            does not count as one.
        r: residual torque (measured minus rigid-body) [N·m], shape (N,).
        offset: the torque offset fitted with the slip model [N·m].
        dt: sample period [s].
        v_still: speed below which the joint is taken to be at rest [rad/s].
        noise: standard deviation of the residual's noise [N·m].
        r_rest: the unfiltered residual at rest (measured torque minus the static
            rigid-body torque), shape (N,); the filter would round off the peak at
            breakaway. Default ``r``.
        n_tail: samples at the end of a rest over which a line is fitted to ``r_rest``;
            its value at the rest's last sample is that rest's peak (noise averaged,
            unbiased, unlike the maximum of noisy samples).
    """
    load = (r if r_rest is None else r_rest) - offset
    still = (np.abs(v) < v_still) & (np.abs(a) < A_STILL)
    edges = np.flatnonzero(np.diff(np.r_[0, still.astype(int), 0]))
    peaks, ramps = [], []
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        if (stop - start) * dt < MIN_REST or stop >= len(v) - 1:
            continue
        after = np.sign(v[min(stop + int(MIN_REST / dt), len(v) - 1)])
        if after != 0:
            # the last n/2 samples see the breakaway through the filter: fit before them
            hi = max(start + 3, stop - n_tail // 2)
            lo = max(start, hi - n_tail)
            k = np.arange(lo, hi)
            line = np.polyfit(k, load[lo:hi], 1) if len(k) > 2 else (0.0, load[stop - 1])
            peaks.append(float(after * np.polyval(line, stop - 1 + LEAD * n_tail)))
            ramps.append(abs(float(line[0])) * 0.5 * n_tail)
    if peaks:
        peaks_arr = np.array(peaks)
        med = float(np.median(peaks_arr))
        spread = 1.4826 * float(np.median(np.abs(peaks_arr - med))) / np.sqrt(len(peaks))
        std = float(np.sqrt(spread**2 + noise**2 + np.median(ramps) ** 2))
        return BreakawayEstimate(max(med, 0.0), std, "rests", len(peaks),
                                 v_still)
    slow = np.abs(v) <= np.percentile(np.abs(v), 2.0)
    env = np.abs(load[slow])
    high = float(np.percentile(env, 95))
    spread = float(np.percentile(env, 97.5) - np.percentile(env, 92.5))
    return BreakawayEstimate(high, float(np.hypot(spread, noise)), "envelope",
                             int(slow.sum()), v_still)
