"""Reproductions of Section 5 of Cai & Song (1994): ``stickslip paper case1|case2``."""

from .case1 import run_case1

CASES = {"case1": run_case1}

__all__ = ["CASES", "run_case1"]
