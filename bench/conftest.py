"""Session fixtures of the benchmarks: the seeded sets, the directions and the ``lp:highs`` references.

Everything here is built once per session, outside any timed region: set
construction (and the triangle and qhull facets, cached on each set), the
direction batches and the reference λ of the checked rows.
"""

from __future__ import annotations

import numpy as np
import pytest

import alloc
from alloc import AttainableMomentSet
from alloc.geometry import kernels

from ._cases import REFERENCE, SHAPES, check_indices, geometric_methods, make_set, master_directions


class References:
    """``lp:highs`` boundary scales of the checked rows of each (set, batch size), computed once and cached.

    Parameters
    ----------
    sets : dict
        ``(k, m) -> AttainableMomentSet``.
    directions : dict
        ``k -> (MAX_N, k)`` direction array; a batch of n is its first n rows.
    """

    def __init__(
        self, sets: dict[tuple[int, int], AttainableMomentSet], directions: dict[int, np.ndarray]
    ) -> None:
        self._sets = sets
        self._directions = directions
        self._cache: dict[tuple[int, int, int, str], tuple[np.ndarray, np.ndarray]] = {}

    def get(self, k: int, m: int, n: int, method: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Checked row indices of an n-batch and their reference λ, from a method other than the one checked.

        Parameters
        ----------
        k, m : int
            Shape of the set.
        n : int
            Batch size.
        method : str, optional
            The method being checked: ``lp:highs`` is checked against ``hrep``
            (never against itself), every other method against ``lp:highs``.

        Returns
        -------
        idx : ndarray of int, shape (c,)
            ``check_indices(n)``, c <= ``CHECK_N``.
        lam : ndarray, shape (c,)
            λ of rows ``idx`` by the reference method, all finite.
        """
        reference = "hrep" if method == REFERENCE else REFERENCE
        key = (k, m, n, reference)
        if key not in self._cache:
            idx = check_indices(n)
            lam = alloc.boundary_scale(self._sets[(k, m)], self._directions[k][idx], method=reference)
            if not np.all(np.isfinite(lam)):
                raise RuntimeError(f"reference {reference} failed on k={k}, m={m}, n={n}")
            self._cache[key] = (idx, lam)
        return self._cache[key]


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels_loaded() -> bool:
    """Load the compiled kernels (when numba is installed) before any benchmark, outside the timed regions.

    With ``ALLOC_RAY_KERNEL`` unset, a process runs the numpy kernel until it
    has scored ``FIRST_LOAD_SCORES`` pairs (``kernels.call_backend``); loading
    the module first makes every ``hrep`` row time the compiled kernel a
    long-running process uses, whatever the benchmarks' order.
    """
    return kernels.load_compiled()


@pytest.fixture(scope="session")
def available() -> frozenset[str]:
    """Methods whose packages import here (imports the LP packages once)."""
    return frozenset(alloc.available_methods())


@pytest.fixture(scope="session")
def directions() -> dict[int, np.ndarray]:
    """Seeded unit directions per dimension k; a batch of n is the first n rows."""
    return {k: master_directions(k) for k in sorted({k for k, _ in SHAPES})}


@pytest.fixture(scope="session")
def bench_sets(directions: dict[int, np.ndarray]) -> dict[tuple[int, int], AttainableMomentSet]:
    """One seeded set per (k, m), with the per-set caches of the geometric methods already built.

    One ray per geometric method builds what that method caches on the set
    (rotated triangles, qhull facets), so no benchmark times it.
    """
    sets = {}
    for k, m in SHAPES:
        ams = make_set(k, m)
        for method in geometric_methods(k):
            alloc.boundary_scale(ams, directions[k][:1], method=method)
        sets[(k, m)] = ams
    return sets


@pytest.fixture(scope="session")
def references(
    bench_sets: dict[tuple[int, int], AttainableMomentSet], directions: dict[int, np.ndarray]
) -> References:
    """The session's cache of ``lp:highs`` reference λ (see :class:`References`)."""
    return References(bench_sets, directions)
