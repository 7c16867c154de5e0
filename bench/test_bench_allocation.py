"""Benchmarks of :func:`alloc.direct_allocation`: geometric at n = 10,000, every LP method at n = 100.

Demands are the benchmark directions scaled to lengths of 0.5-1.5 times the
set's median boundary scale, so about half are attainable and half are
scaled back to the boundary.  Each benchmark first checks λ against
``lp:highs`` (<= 200 rows), statuses, limits and the moment residual of every
demand, and only then times it.  Groups are ``alloc-k{k}-m{m}-n{n}``.
"""

from __future__ import annotations

import numpy as np
import pytest
from pytest_benchmark.fixture import BenchmarkFixture

import alloc
from alloc import AllocationResult, AttainableMomentSet

from ._cases import allocation_cases, assert_scale_matches, demand_radii, rounds, rtol, run_benchmark
from .conftest import References


def check_allocation(
    res: AllocationResult,
    ams: AttainableMomentSet,
    demands: np.ndarray,
    idx: np.ndarray,
    ref_scale: np.ndarray,
    method: str,
    what: str,
) -> None:
    """Assert that ``res`` is a correct direct allocation of ``demands``.

    Parameters
    ----------
    res : AllocationResult
        What :func:`alloc.direct_allocation` returned.
    ams : AttainableMomentSet
    demands : ndarray, shape (n, k)
        The demands, relative to the origin.
    idx : ndarray of int
        Rows checked against the reference.
    ref_scale : ndarray, shape (len(idx),)
        Reference λ of those demands.
    method : str
        Allocation method (sets the tolerance).
    what : str
        Label for the failure messages.
    """
    n = demands.shape[0]
    assert res.u.shape == (n, ams.m), what
    assert np.all(res.status == "optimal"), f"{method}: not all optimal ({what})"
    assert_scale_matches(res.scale[idx], ref_scale, method, what)
    assert np.all((res.u >= ams.u_min) & (res.u <= ams.u_max)), f"{method}: commands outside limits ({what})"
    # Moment residual, recomputed from u and λ (not from res.achieved).
    target = ams.origin + demands * np.minimum(res.scale, 1.0)[:, None]
    size = float(np.sum(np.linalg.norm(ams.generators, axis=0)))
    worst = float(np.max(np.abs(res.u @ ams.B.T - target)))
    assert worst <= rtol(method) * size, f"{method}: moment residual {worst:.3g} ({what})"
    share = float(np.mean(res.attainable))
    assert 0.0 < share < 1.0, f"{method}: demands should be partly attainable, got {share:.0%} ({what})"


@pytest.mark.parametrize(("k", "m", "n", "method"), allocation_cases())
def test_direct_allocation(
    benchmark: BenchmarkFixture,
    bench_sets: dict[tuple[int, int], AttainableMomentSet],
    directions: dict[int, np.ndarray],
    references: References,
    available: frozenset[str],
    k: int,
    m: int,
    n: int,
    method: str,
) -> None:
    """``direct_allocation(ams, demands, method)`` for n demands.

    ``"geometric"`` allocates on the bounding facets in closed form (the
    origin's commands are cached on the set by the check call); LP methods
    build their model inside every call and solve n + 2 LPs (two for the
    origin's commands), so that set-up is part of their timed cost.
    """
    if method != "geometric" and method not in available:
        pytest.skip(f"{method} is not installed")
    ams = bench_sets[(k, m)]
    d = directions[k][:n]
    idx, ref = references.get(k, m, n)
    radii = demand_radii(n, float(np.median(ref)))
    demands = d * radii[:, None]
    ref_scale = ref / radii[idx]  # λ(c d) = λ(d) / c
    solver = "hrep" if method == "geometric" else method  # the case keeps its table name; the solver is rays' "hrep"
    check_allocation(
        alloc.direct_allocation(ams, demands, solver=solver), ams, demands, idx, ref_scale, method, "before timing"
    )

    benchmark.extra_info.update(kind="alloc", k=k, m=m, n=n, method=method)
    res = run_benchmark(benchmark, lambda: alloc.direct_allocation(ams, demands, solver=solver), rounds(method, n))
    check_allocation(res, ams, demands, idx, ref_scale, method, "timed result")
