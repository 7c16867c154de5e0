"""alloc: control allocation and controllability analysis for aircraft with many redundant effectors.

Attainable moment sets of ``m = B u`` with box-limited inputs, exact ray
solvers (closed-form facets, the rotated-triangle method of Zhang et al. 2021,
qhull) and direct allocation by geometry or by linear programs (HiGHS,
Clarabel, cvxpy, scipy).
"""

from .allocation import AllocationResult, direct_allocation
from .errors import AllocError
from .geometry import AttainableMomentSet, uniform_directions
from .rays import ALL_METHODS, RayResult, available_methods, boundary_scale, solve_rays

__version__ = "0.1.0"

__all__ = [
    "AttainableMomentSet",
    "boundary_scale",
    "solve_rays",
    "RayResult",
    "direct_allocation",
    "AllocationResult",
    "available_methods",
    "ALL_METHODS",
    "uniform_directions",
    "AllocError",
]
