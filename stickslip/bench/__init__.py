"""Speed and accuracy benchmarks (``stickslip bench``): costs as ratios to Pinocchio's own
calls measured in the same run, accuracy against analytic answers, and MuJoCo side by
side when it is installed (the ``bench`` extra)."""

from .suite import bars, machine, run_benchmarks, summary_line

__all__ = ["bars", "machine", "run_benchmarks", "summary_line"]
