"""λ(d): the boundary scale of rays from the origin of an attainable moment set.

One method table (:mod:`alloc.rays.methods`) names every way alloc computes
λ, which sets each applies to and its verification tolerance; the geometric
methods live in :mod:`alloc.rays.geometric`, the LP backends in
:mod:`alloc.rays.lp`, and the harness that compares them in
:mod:`alloc.rays.verify`.
"""

from .solve import (
    ALL_METHODS,
    AUTO_METHOD,
    GEOMETRIC_METHODS,
    RayResult,
    available_methods,
    boundary_scale,
    check_method,
    hrep_scale,
    resolve_method,
    solve_rays,
)

__all__ = ["ALL_METHODS", "AUTO_METHOD", "GEOMETRIC_METHODS", "RayResult", "available_methods", "boundary_scale", "check_method",
           "hrep_scale", "resolve_method", "solve_rays"]
