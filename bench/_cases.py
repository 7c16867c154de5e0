"""What the benchmarks run: the sets, the directions, the sizes, the tolerances and the round counts.

Everything is seeded, so every run times the same problems.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np
import pytest
from pytest_benchmark.fixture import BenchmarkFixture

import alloc
from alloc import AttainableMomentSet
from alloc.rays.lp import LP_METHODS
from alloc.rays.methods import METHODS, method_names

#: (k, m) of the benchmark sets: generalized forces x effectors.
SHAPES: tuple[tuple[int, int], ...] = ((3, 8), (3, 16), (4, 8), (4, 16))
#: Batch sizes for the geometric ray methods.
GEOMETRIC_N: tuple[int, ...] = (1, 10_000, 200_000)
#: Batch sizes for the LP ray methods (one LP per direction: never more than 1,000).
LP_N: tuple[int, ...] = (1, 1_000)
#: Demands per call in the direct-allocation benchmarks.
ALLOCATION_GEOMETRIC_N: int = 10_000
ALLOCATION_LP_N: int = 100
#: Largest number of directions checked against the ``lp:highs`` reference per benchmark.
CHECK_N: int = 200
#: The reference method every answer is checked against.
REFERENCE: str = "lp:highs"
#: The baseline of the speed-up column of ``bench/report.py``.
BASELINE: str = "scipy"

GEOMETRIC_METHODS: tuple[str, ...] = method_names("geometric")
MAX_N: int = max(GEOMETRIC_N)

T = TypeVar("T")


def geometric_methods(k: int) -> tuple[str, ...]:
    """Geometric ray methods that apply to the benchmark set of dimension ``k`` (from the method table)."""
    ams = make_set(k, max(m for kk, m in SHAPES if kk == k))
    return tuple(method for method in GEOMETRIC_METHODS if METHODS[method].applies(ams))


def rtol(method: str) -> float:
    """Relative tolerance of ``method`` against the ``lp:highs`` reference (the method table's).

    ``"geometric"`` (direct allocation from the closed-form facets) has ``hrep``'s.
    """
    return METHODS["hrep" if method == "geometric" else method].tolerance


def set_seed(k: int, m: int) -> int:
    """Seed of the random set of shape (k, m)."""
    return 1000 + 100 * k + m


def make_set(k: int, m: int) -> AttainableMomentSet:
    """The seeded benchmark set of shape (k, m).

    Random effectiveness matrix, asymmetric limits (``u_min`` in
    [-1.05, -0.05], ``u_max`` in [0.1, 1.1]) and an origin at a random
    interior point ``B u_o`` with each ``u_o`` 20-80 % of the way between its
    limits (like a hover point).

    Parameters
    ----------
    k, m : int
        Generalized forces and effectors.

    Returns
    -------
    AttainableMomentSet
    """
    B, u_min, u_max, origin = set_data(k, m)
    return AttainableMomentSet(B, u_min, u_max, origin=origin)


def set_data(k: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(B, u_min, u_max, origin)`` of the seeded benchmark set of shape (k, m)."""
    rng = np.random.default_rng(set_seed(k, m))
    B = rng.standard_normal((k, m))
    u_min = -rng.random(m) - 0.05
    u_max = rng.random(m) + 0.1
    origin = B @ (u_min + (u_max - u_min) * rng.uniform(0.2, 0.8, m))
    return B, u_min, u_max, origin


def master_directions(k: int) -> np.ndarray:
    """``MAX_N`` seeded unit directions in R^k; a batch of n is the first n rows."""
    return alloc.uniform_directions(MAX_N, k, seed=7000 + k)


def check_indices(n: int) -> np.ndarray:
    """Rows of an n-batch that are checked: all if ``n <= CHECK_N``, else ``CHECK_N`` spread over the batch.

    Spreading them (rather than taking the first rows) also checks the last
    chunks of the vectorised solvers.
    """
    if n <= CHECK_N:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, CHECK_N).round().astype(np.intp))


def demand_radii(n: int, median_scale: float) -> np.ndarray:
    """Lengths of the n demands: ``median_scale`` times U(0.5, 1.5), so about half are attainable."""
    return median_scale * np.random.default_rng(9000 + n).uniform(0.5, 1.5, n)


def rounds(method: str, n: int) -> int | None:
    """Timed rounds for a slow case (one call each), or None for pytest-benchmark's calibration.

    Keeps a full timed run of ``pytest bench`` within a few minutes on two cores.
    """
    if method in LP_METHODS:
        return 3 if n >= 1_000 else (5 if n >= 100 else None)
    if n >= 100_000:
        return 3
    return None


def _group(kind: str, k: int, m: int, n: int | None = None) -> str:
    """Benchmark group name: ``k3-m8-n1000`` for rays, ``alloc-k3-m8-n100``, ``construct-k3-m8``."""
    base = f"k{k}-m{m}" + ("" if n is None else f"-n{n}")
    return base if kind == "rays" else f"{kind}-{base}"


def _param(kind: str, k: int, m: int, n: int, method: str) -> object:
    return pytest.param(
        k, m, n, method, id=f"k{k}-m{m}-n{n}-{method}", marks=pytest.mark.benchmark(group=_group(kind, k, m, n))
    )


def geometric_ray_cases() -> list[object]:
    """``pytest.param(k, m, n, method)`` for the geometric ray benchmarks, ids like ``k3-m8-n1-hrep``."""
    return [_param("rays", k, m, n, method) for k, m in SHAPES for n in GEOMETRIC_N for method in geometric_methods(k)]


def lp_ray_cases() -> list[object]:
    """``pytest.param(k, m, n, method)`` for the LP ray benchmarks, ids like ``k3-m8-n1000-scipy``."""
    return [_param("rays", k, m, n, method) for k, m in SHAPES for n in LP_N for method in LP_METHODS]


#: Batch sizes of the like-for-like benchmarks (set built inside every timed call).
SETUP_N: tuple[int, ...] = (1, 100)


def setup_ray_cases() -> list[object]:
    """``pytest.param(k, m, n, method)`` for the benchmarks that build the set in every call, ids like ``k3-m8-n1-qhull``."""
    return [_param("setup", k, m, n, method) for k, m in SHAPES for n in SETUP_N
            for method in (*geometric_methods(k), "lp:highs", "scipy")]


def allocation_cases() -> list[object]:
    """``pytest.param(k, m, n, method)`` for the direct-allocation benchmarks (geometric and every LP)."""
    cases = []
    for k, m in SHAPES:
        cases.append(_param("alloc", k, m, ALLOCATION_GEOMETRIC_N, "geometric"))
        cases.extend(_param("alloc", k, m, ALLOCATION_LP_N, method) for method in LP_METHODS)
    return cases


def construction_cases() -> list[object]:
    """``pytest.param(k, m)`` for the set-construction benchmarks, group ``construct-k3-m8``."""
    return [
        pytest.param(k, m, id=f"k{k}-m{m}", marks=pytest.mark.benchmark(group=_group("construct", k, m)))
        for k, m in SHAPES
    ]


def run_benchmark(benchmark: BenchmarkFixture, fn: Callable[[], T], n_rounds: int | None) -> T:
    """Time ``fn`` and return its last result.

    Parameters
    ----------
    benchmark : BenchmarkFixture
        pytest-benchmark's fixture.
    fn : callable
        The call to time, without arguments.
    n_rounds : int or None
        None: pytest-benchmark's own calibration (fast calls); else that many
        rounds of one call each, no warm-up (slow calls).

    Returns
    -------
    object
        What ``fn`` returned on the last timed call.
    """
    if n_rounds is None:
        return benchmark(fn)
    return benchmark.pedantic(fn, rounds=n_rounds, iterations=1, warmup_rounds=0)


def assert_scale_matches(lam: np.ndarray, ref: np.ndarray, method: str, what: str) -> None:
    """Assert finite λ equal to the ``lp:highs`` reference within :func:`rtol` of ``method``."""
    assert np.all(np.isfinite(lam)), f"{method}: non-finite λ ({what})"
    np.testing.assert_allclose(lam, ref, rtol=rtol(method), atol=0.0, err_msg=f"{method} vs {REFERENCE} ({what})")
