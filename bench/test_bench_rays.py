"""Benchmarks of :func:`alloc.boundary_scale`: every method, four set shapes, three batch sizes.

Each benchmark first checks its answer against ``lp:highs`` (on at most 200
rows of the batch, reference computed once per session) and only then times
it; the result of the timed calls is checked again.  Groups are
``k{k}-m{m}-n{n}``, so each group compares the methods on one problem.
"""

from __future__ import annotations

import numpy as np
import pytest
from pytest_benchmark.fixture import BenchmarkFixture

import alloc
from alloc import AttainableMomentSet

from ._cases import assert_scale_matches, geometric_ray_cases, lp_ray_cases, rounds, run_benchmark, setup_ray_cases
from .conftest import References


@pytest.mark.parametrize(("k", "m", "n", "method"), geometric_ray_cases())
def test_rays_geometric(
    benchmark: BenchmarkFixture,
    bench_sets: dict[tuple[int, int], AttainableMomentSet],
    directions: dict[int, np.ndarray],
    references: References,
    k: int,
    m: int,
    n: int,
    method: str,
) -> None:
    """``boundary_scale(ams, d, method)`` for a batch of n directions, geometric methods.

    The set's facets (and the triangles / qhull facets, cached on the set) are
    built in the session fixture, so this times the ray solve alone.  The
    check runs the full batch and compares the spread-out checked rows.
    """
    ams = bench_sets[(k, m)]
    d = directions[k][:n]
    idx, ref = references.get(k, m, n, method)
    assert_scale_matches(alloc.boundary_scale(ams, d, method=method)[idx], ref, method, "before timing")

    benchmark.extra_info.update(kind="rays", k=k, m=m, n=n, method=method)
    lam = run_benchmark(benchmark, lambda: alloc.boundary_scale(ams, d, method=method), rounds(method, n))
    assert lam.shape == (n,)
    assert_scale_matches(lam[idx], ref, method, "timed result")


@pytest.mark.parametrize(("k", "m", "n", "method"), lp_ray_cases())
def test_rays_lp(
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
    """``boundary_scale(ams, d, method)`` for a batch of n directions, one LP per direction.

    LP methods build their solver model (and cvxpy compiles its problem)
    inside every ``boundary_scale`` call, so that set-up is part of the timed
    per-call cost; at n = 1 it is most of it.  The check solves only the
    checked rows (<= 200), the timed calls solve the whole batch.
    """
    if method not in available:
        pytest.skip(f"{method} is not installed")
    ams = bench_sets[(k, m)]
    d = directions[k][:n]
    idx, ref = references.get(k, m, n, method)
    assert_scale_matches(alloc.boundary_scale(ams, d[idx], method=method), ref, method, "before timing")

    benchmark.extra_info.update(kind="rays", k=k, m=m, n=n, method=method)
    lam = run_benchmark(benchmark, lambda: alloc.boundary_scale(ams, d, method=method), rounds(method, n))
    assert lam.shape == (n,)
    assert_scale_matches(lam[idx], ref, method, "timed result")


@pytest.mark.parametrize(("k", "m", "n", "method"), setup_ray_cases())
def test_rays_with_setup(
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
    """Like for like: every timed call builds a new set from (B, u_min, u_max, origin) and then solves n rays.

    Geometric methods pay their facets (and triangles or qhull facets) in
    every call, as LP methods pay their model: the group compares the cost of
    answering n directions of a set seen for the first time.
    """
    if method not in available:
        pytest.skip(f"{method} is not installed")
    base = bench_sets[(k, m)]
    d = directions[k][:n]
    idx, ref = references.get(k, m, n, method)

    def fresh() -> np.ndarray:
        ams = AttainableMomentSet(base.B, base.u_min, base.u_max, origin=base.origin)
        return alloc.boundary_scale(ams, d, method=method)

    assert_scale_matches(fresh()[idx], ref, method, "before timing")
    benchmark.extra_info.update(kind="rays-setup", k=k, m=m, n=n, method=method)
    lam = run_benchmark(benchmark, fresh, rounds(method, n))
    assert_scale_matches(lam[idx], ref, method, "timed result")
