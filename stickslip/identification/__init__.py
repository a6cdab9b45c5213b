"""Identification: what the paper's controllers assume known, measured or estimated.

:mod:`.breakaway` measures breakaway torques in simulation as on a test bench;
:mod:`.gravity` estimates G(q) from them (Appendix A of Cai & Song).
"""

from .breakaway import Breakaway, measure_breakaway
from .gravity import GravityEstimate, GravityRegressor, estimate_gravity

__all__ = ["Breakaway", "GravityEstimate", "GravityRegressor", "estimate_gravity",
           "measure_breakaway"]
