"""Benchmark of :class:`alloc.AttainableMomentSet` construction, one group per (k, m).

Construction computes the closed-form facets (every (k-1)-subset of
generators) and checks the origin; it is what every geometric method relies
on, done once per set.  The LP methods do not use it: they build their own
solver model inside every ``boundary_scale`` / ``direct_allocation`` call, so
their set-up cost shows in their per-call time (at n = 1), not here.
"""

from __future__ import annotations

import numpy as np
import pytest
from pytest_benchmark.fixture import BenchmarkFixture

import alloc
from alloc import AttainableMomentSet

from ._cases import MAX_N, assert_scale_matches, construction_cases, run_benchmark, set_data
from .conftest import References


@pytest.mark.parametrize(("k", "m"), construction_cases())
def test_construct_set(
    benchmark: BenchmarkFixture,
    directions: dict[int, np.ndarray],
    references: References,
    k: int,
    m: int,
) -> None:
    """``AttainableMomentSet(B, u_min, u_max, origin=...)`` for the seeded (k, m) set.

    Before timing, a freshly built set's ``hrep`` λ is checked against
    ``lp:highs``.  The LP methods build their model inside ``boundary_scale``
    (not here): that is part of their per-call cost at n = 1.
    """
    B, u_min, u_max, origin = set_data(k, m)
    idx, ref = references.get(k, m, MAX_N)
    fresh = AttainableMomentSet(B, u_min, u_max, origin=origin)
    assert_scale_matches(alloc.boundary_scale(fresh, directions[k][idx], method="hrep"), ref, "hrep", "new set")

    benchmark.extra_info.update(kind="construct", k=k, m=m, n=0, method="construct")
    built = run_benchmark(benchmark, lambda: AttainableMomentSet(B, u_min, u_max, origin=origin), None)
    np.testing.assert_array_equal(built.offsets, fresh.offsets)
