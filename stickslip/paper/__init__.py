"""Reproductions of Section 5 of Cai & Song (1994): ``stickslip paper case1|case2``."""

from .case1 import run_case1
from .case2 import run_case2
from .runs import case_scenario

CASES = {"case1": run_case1, "case2": run_case2}

__all__ = ["CASES", "case_scenario", "run_case1", "run_case2"]
