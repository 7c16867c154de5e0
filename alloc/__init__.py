"""alloc: control allocation and controllability analysis for aircraft with many redundant effectors.

Attainable moment sets of ``m = B u`` with box-limited inputs, exact ray
solvers (closed-form facets, the rotated-triangle method of Zhang et al. 2021,
qhull) and direct allocation by geometry or by linear programs (HiGHS,
Clarabel, cvxpy, scipy); the classic allocators; plants, their hover AMS and
the required-moment-set controllability analysis (Söpper et al. 2021) with
its failure and uncertainty studies.

The plant, set-file and controllability names are imported from their
modules on first use, so ``import alloc`` loads none of those modules.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ._lazy import lazy_exports
from ._result import Result
from .allocation import ALLOCATOR_METHODS, AllocationResult, acai, allocate, compare_allocators, coverage, direct_allocation
from .errors import AllocError
from .geometry import AttainableMomentSet, uniform_directions
from .rays import ALL_METHODS, RayResult, available_methods, boundary_scale, solve_rays

if TYPE_CHECKING:
    from .aircraft import effectiveness_matrix, hover_ams, load_plant
    from .controllability import (
        Requirements,
        RMSResult,
        analyse,
        analyse_failures,
        analyse_uncertainty,
        failure_combinations,
        load_requirements,
        requirements_for,
    )
    from .runtime.files import load_set

__version__ = "0.1.0"

_EAGER = ("ALL_METHODS", "ALLOCATOR_METHODS", "AllocError", "AllocationResult", "AttainableMomentSet", "RayResult", "Result", "acai", "allocate",
          "available_methods", "boundary_scale", "compare_allocators", "coverage", "direct_allocation", "solve_rays", "uniform_directions")
_LAZY: dict[str, tuple[str, ...]] = {
    ".aircraft": ("effectiveness_matrix", "hover_ams", "load_plant"),
    ".runtime.files": ("load_set",),
    ".controllability": ("RMSResult", "Requirements", "analyse", "analyse_failures", "analyse_uncertainty", "failure_combinations",
                         "load_requirements", "requirements_for"),
}

_lazy_names, __getattr__, __dir__ = lazy_exports(__name__, _LAZY)
__all__ = sorted(_EAGER + tuple(_lazy_names))
