"""Identification: what the paper's controllers assume known, measured or estimated.

:mod:`.breakaway` measures breakaway torques in simulation as on a test bench;
:mod:`.gravity` estimates G(q) from them (Appendix A of Cai & Song);
:func:`identify` (:mod:`.pipeline`) fits friction and rigid-body models to a joint log
(:mod:`.logs`, :mod:`.friction_fit`, :mod:`.breakaway_estimate`, :mod:`.rigid_body`,
:mod:`.report`, :mod:`.design`; docs/identification.md).
"""

from .breakaway import Breakaway, measure_breakaway
from .gravity import GravityEstimate, GravityRegressor, estimate_gravity
from .logs import JointLog, read_log
from .pipeline import IdentificationResult, identify

__all__ = ["Breakaway", "GravityEstimate", "GravityRegressor", "IdentificationResult",
           "JointLog", "estimate_gravity", "identify", "measure_breakaway", "read_log"]
