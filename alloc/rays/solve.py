"""Boundary scale of rays from the origin of an attainable moment set.

``λ(d)`` is the largest λ >= 0 with ``origin + λ d`` in the set.  Geometric
methods work from the closed-form facets (``"hrep"``), from the paper's
rotated triangles (``"triangles"``) or from qhull (``"qhull"``); LP methods
solve the direct-allocation linear program of Zhang et al. (2021), equation 5,
once per direction.

From an origin on (or within 1e-6 of the size of) the boundary of a small
full-dimensional set, every method's answer is checked against λ in exact
rational arithmetic (:mod:`alloc.rays.exact`) and replaced by it where it is
off by more than the method's tolerance or the rounding floor; LP answers
are reviewed the same way inside the one LP solve path.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._result import Result
from .._validate import as_directions
from ..errors import InputError
from ..geometry.ams import AttainableMomentSet
from . import lp
from .exact import exact_near_boundary, within_tolerance
from .geometric import hrep_scale
from .methods import get_method, method_names

__all__ = [
    "ALL_METHODS",
    "AUTO_METHOD",
    "GEOMETRIC_METHODS",
    "RayResult",
    "available_methods",
    "boundary_scale",
    "check_method",
    "hrep_scale",
    "resolve_method",
    "solve_rays",
]

GEOMETRIC_METHODS: tuple[str, ...] = method_names("geometric")
ALL_METHODS: tuple[str, ...] = method_names()


@dataclass(frozen=True, repr=False)
class RayResult(Result):
    """Boundary scales of a batch of directions, with how they were found.

    Attributes
    ----------
    method : str
    scale : ndarray, shape (n,)
        λ per direction; NaN where the solver did not succeed.
    status : ndarray of str, shape (n,)
        ``"optimal"`` where λ is valid, else the solver's failure status.
    u : ndarray, shape (n, m) or None
        Effector commands at the boundary point ``origin + λ d`` (LP methods only).
    seconds : ndarray, shape (n,) or None
        Wall time of each direction's solve (LP methods, one call each); a
        timing, under ``"timings"`` in :meth:`to_dict`.
    """

    _timing_fields = ("seconds",)
    _summary_fields = ("method", "n", "n_optimal")

    method: str
    scale: np.ndarray
    status: np.ndarray
    u: np.ndarray | None = None
    seconds: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of directions."""
        return int(self.scale.shape[0])

    @property
    def n_optimal(self) -> int:
        """Number of directions whose λ is valid (status ``"optimal"``)."""
        return int(np.count_nonzero(self.status == "optimal"))


def available_methods() -> tuple[str, ...]:
    """Methods usable here: every geometric method and each LP method whose package imports."""
    return GEOMETRIC_METHODS + lp.available_lp_methods()


#: The method that picks per set: ``"hrep"`` when the closed-form facets fit in memory, else ``"lp:highs"``.
AUTO_METHOD = "auto"


def resolve_method(ams: AttainableMomentSet, method: object) -> str:
    """The method that will run: ``method`` itself, or for ``"auto"`` the fastest exact method this set allows.

    Parameters
    ----------
    ams : AttainableMomentSet
    method : str
        ``"auto"`` or one of :data:`ALL_METHODS`.

    Returns
    -------
    str
        ``"hrep"`` (vectorised closed-form facets) when the set's facets were
        built, ``"lp:highs"`` (one LP per direction) when they exceed the
        memory limit (:func:`alloc.geometry.zonotope.facet_memory_limit`).
    """
    if method == AUTO_METHOD:
        return "hrep" if ams.facets_available else "lp:highs"
    return check_method(method)


def check_method(method: object) -> str:
    """Return ``method`` if it is a known method name, else raise :class:`UnknownMethodError`."""
    return get_method(method).name


def solve_rays(
    ams: AttainableMomentSet,
    directions: object,
    *,
    method: str = AUTO_METHOD,
    warm_start: bool = True,
    progress: Callable[[int], None] | None = None,
) -> RayResult:
    """Boundary scale of each direction with its status (and, for LPs, u and time per call).

    Parameters
    ----------
    ams : AttainableMomentSet
    directions : array_like, shape (n, k) or (k,)
        Query directions; need not be unit length (λ is in units of each row's length).
    method : str
        ``"auto"`` (default: ``"hrep"``, or ``"lp:highs"`` for a set whose
        facets exceed the memory limit; see :func:`resolve_method`) or one of
        :data:`ALL_METHODS`.
    warm_start : bool
        For ``"lp:highs"``: keep the basis between directions (hot start);
        False starts every LP cold.  Ignored by the other methods.
    progress : callable, optional
        Called with the number of directions just finished (LP methods call it
        once per direction, geometric methods once per batch).

    Returns
    -------
    RayResult
    """
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    method = resolve_method(ams, method)
    record = get_method(method)
    d = as_directions(directions, ams.k)
    n = d.shape[0]
    if record.scale is not None:
        scale = _exact_near_boundary(ams, d, record.scale(ams, d), record.tolerance)
        finite = np.isfinite(scale)
        if finite.all():
            status = np.full(n, "optimal")
        else:
            status = np.where(finite, "optimal", "failed")
            scale = np.where(finite, scale, np.nan)
        if progress is not None:
            progress(n)
        return RayResult(method, scale, status)

    solver = lp.make_lp_solver(method, ams, warm_start=warm_start)
    scale = np.empty(n)
    status = np.empty(n, dtype=object)
    u = np.empty((n, ams.m))
    seconds = np.empty(n)
    clock = time.perf_counter
    for i in range(n):
        t0 = clock()
        sol = solver.solve(d[i])
        seconds[i] = clock() - t0
        scale[i], status[i], u[i] = sol.scale, sol.status, sol.u
        if progress is not None:
            progress(1)
    return RayResult(method, scale, status.astype(str), u, seconds)


def _exact_near_boundary(ams: AttainableMomentSet, d: np.ndarray, scale: np.ndarray, tol: float) -> np.ndarray:
    """``scale``, with the exact λ where it is off by more than ``tol`` and the origin is near the boundary of a small set.

    From an origin on a vertex, edge or facet, float facets put a direction
    along a face through the origin on either side of it (:mod:`alloc.rays.exact`);
    the exact λ (rational arithmetic, :func:`~alloc.rays.exact.exact_rays`)
    replaces every answer further from it than the method's tolerance or the
    rounding floor.  Sets whose origin is deeper inside, large sets and flat
    ones are returned as they are.
    """
    exact = exact_near_boundary(ams, ams.B, ams.u_min, ams.u_max, ams.origin, ams.size)
    if exact is None:
        return scale
    lam = exact.scales(d)
    ok = within_tolerance(scale, lam, ams.size, np.linalg.norm(d, axis=1), tol)
    return np.where(ok, scale, lam)


def boundary_scale(ams: AttainableMomentSet, directions: object, *, method: str = AUTO_METHOD) -> np.ndarray:
    """Largest λ >= 0 with ``ams.origin + λ d`` in the set, for each row d of ``directions``.

    Parameters
    ----------
    ams : AttainableMomentSet
        The set; its H-representation is ``normals @ (x - origin) <= offsets``.
    directions : array_like, shape (n, k) or (k,)
        Query directions, one per row; need not be unit length.
    method : str
        ``"auto"`` (default: ``"hrep"`` when the set's facets fit in memory,
        else ``"lp:highs"``), ``"hrep"`` (vectorised over the closed-form facets),
        ``"triangles"`` (the paper's rotated-triangle solver, k = 3),
        ``"qhull"`` (facets from qhull on the 2^m corners), or an LP method:
        ``"lp:highs"``, ``"lp:clarabel"``, ``"cvxpy:HIGHS"``,
        ``"cvxpy:CLARABEL"``, ``"scipy"``.

    Returns
    -------
    ndarray, shape (n,)
        λ, in units of each direction's length (so ``λ(c d) = λ(d) / c``).
        0 where the direction leaves a flat set or leaves from a boundary
        origin; NaN where an LP did not solve (see :func:`solve_rays` for the
        status).
    """
    return solve_rays(ams, directions, method=method).scale
