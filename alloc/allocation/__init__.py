"""Allocators: a demand in, effector commands out.

Direct allocation (:func:`direct_allocation`, by geometry or LP) and the
classic family beside it through one entry point (:func:`allocate`):
pseudo-inverse and weighted pseudo-inverse with clipping or scaling, the
redistributed pseudo-inverse and the cascaded generalized inverse (as their
sources, and their best-iterate variants), daisy chaining and weighted least
squares by an active-set method with its optimality checked.  One registry
(:data:`ALLOCATOR_METHODS`, :mod:`alloc.allocation.registry`) names them all,
with their options, kernels and sources.  Around them:
the share of the AMS each reaches (:func:`coverage`), the available control
authority index (:func:`acai`), rate-limited sequences (:func:`simulate`,
:func:`rate_limited_ams`) and a comparison of them all
(:func:`compare_allocators`).  Demands and achieved moments are relative to
``ams.origin`` throughout.
"""

from .acai import ACAI_CONVENTIONS, acai
from .allocate import DEFAULT_RTOL, allocate
from .compare import (
    DEFAULT_METHODS,
    PRESETS,
    AllocatorSpec,
    CompareResult,
    compare_allocators,
)
from .coverage import CoverageResult, coverage, reach_scale
from .direct import DIRECT_SOLVERS, AllocationResult, direct_allocation
from .options import (
    CgiOptions,
    DaisyOptions,
    DirectOptions,
    PinvOptions,
    RpiOptions,
    WlsOptions,
    WpinvOptions,
)
from .rate import SimulationResult, frame_bounds, rate_limited_ams, simulate
from .registry import ALLOCATORS as ALLOCATOR_METHODS
from .registry import AllocatorRecord
from .result import STATUSES, AllocatorResult

__all__ = [
    "ACAI_CONVENTIONS",
    "ALLOCATOR_METHODS",
    "DEFAULT_METHODS",
    "DEFAULT_RTOL",
    "DIRECT_SOLVERS",
    "PRESETS",
    "STATUSES",
    "AllocationResult",
    "AllocatorRecord",
    "AllocatorResult",
    "AllocatorSpec",
    "CgiOptions",
    "CompareResult",
    "CoverageResult",
    "DaisyOptions",
    "DirectOptions",
    "PinvOptions",
    "RpiOptions",
    "SimulationResult",
    "WlsOptions",
    "WpinvOptions",
    "acai",
    "allocate",
    "compare_allocators",
    "coverage",
    "direct_allocation",
    "frame_bounds",
    "rate_limited_ams",
    "reach_scale",
    "simulate",
]
