"""How much of the AMS an allocator reaches: :func:`coverage` and the reach along rays, :func:`reach_scale`.

The reachable set of an allocator is the set of demands it meets with zero
error (within ``tol``).  Its share of the AMS volume is

* exact for the linear allocators (``"pinv"``, ``"wpinv"``): the demands
  met without saturation are ``{d : lo <= u_o + P d <= hi}``, a polytope
  (QCAT's ``vview`` set); its volume comes from the intersection of those
  half-spaces (scipy ``HalfspaceIntersection`` + ``ConvexHull``);
* 1 by construction for ``"direct"`` (direct allocation meets every
  attainable demand: Durham 1993);
* for an allocator whose reached set is not known to be star-shaped from
  the origin (registry ``reach="unknown"``: the redistributing methods,
  daisy chaining, WLS), estimated from points drawn uniformly in the AMS
  (``how="points"``): a uniform direction d, ``t = lambda(d) s^(1/k)`` with
  s uniform in [0, 1], weighted by ``lambda(d)^k`` (the ratio estimator
  ``sum lambda_i^k met_i / sum lambda_i^k``, consistent for any reached set,
  with the delta-method standard error).  The reached set of ``"rpi"`` is
  not star-shaped: along one F-18 HARV ray it meets, misses, meets and
  misses the demand again (t / lambda = 0.987, 0.990, 0.9915, 0.9935), so
  the ray estimate below, which finds one met/unmet boundary per ray, is
  biased for it;
* otherwise (``reach="star-shaped"``, or ``mode="rays"``) estimated along
  rays: for a star-shaped reachable set
  ``vol = V_ball * E_d[rho(d)^k]`` over uniform unit directions d, where
  ``rho(d)`` is the largest t with the demand ``t d`` met.  The share is
  estimated as ``sum rho_i^k / sum lambda_i^k`` over the same directions
  (``lambda`` the AMS boundary scale; this ratio estimator is exact, 1, for
  an allocator that reaches the whole AMS), with the delta-method standard
  error.  ``rho`` is found by bisection on ``[0, lambda(d)]``: no allocator
  meets a demand beyond the AMS, so ``lambda`` brackets it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._result import Result
from .._validate import as_count, as_directions, as_finite_float
from ..errors import FlatSetError, InputError
from ..geometry.ams import AttainableMomentSet
from ..geometry.directions import uniform_directions
from ..rays import boundary_scale
from ._core import weighted_pinv
from .allocate import Prepared, default_tol
from .registry import ALLOCATORS, check_method

__all__ = [
    "BISECTION_RTOL",
    "COVERAGE_MODES",
    "POINTS_PER_DIRECTION",
    "CoverageResult",
    "coverage",
    "linear_region_volume",
    "reach_scale",
]

#: Modes of :func:`coverage`.
COVERAGE_MODES: tuple[str, ...] = ("auto", "exact", "rays", "points")
#: Default bisection tolerance on t, relative to lambda(d).
BISECTION_RTOL: float = 1e-6
#: Points drawn per requested direction by the point estimate: the solves the ray bisection spends per direction
#: at the default tolerance (ceil(log2(1 / BISECTION_RTOL)) = 20), so both estimates cost about the same.
POINTS_PER_DIRECTION: int = 20


@dataclass(frozen=True, repr=False)
class CoverageResult(Result):
    """Share of the AMS volume an allocator reaches.

    Attributes
    ----------
    method : str
        The allocator (label).
    ratio : float
        Reached volume / AMS volume, in [0, 1].
    exact : bool
        True for the closed-form cases (linear region, direct allocation).
    reach : str
        What the registry knows of the allocator's reached set
        (:data:`alloc.allocation.registry.REACH_KINDS`); a ``"rays"``
        estimate of one that is not ``"star-shaped"`` assumes what is not
        known.
    standard_error : float
        Monte-Carlo standard error of ``ratio`` (0 when exact).
    n : int
        Directions (rays) or points (points) used; 0 when exact.
    how : str
        ``"linear-region"``, ``"by-construction"``, ``"rays"`` or ``"points"``.
    volume : float
        Reached volume (moment units^k).
    ams_volume : float
        AMS volume.
    tol : float
        Moment error counted as met.
    bisection_rtol : float
        Tolerance of the bisection on t, relative to lambda(d) (rays only; 0 otherwise).
    """

    method: str
    ratio: float
    exact: bool
    reach: str
    standard_error: float
    n: int
    how: str
    volume: float
    ams_volume: float
    tol: float
    bisection_rtol: float

    _summary_fields = ("method", "ratio", "how", "standard_error")


def _met(prepared: Prepared, demands: np.ndarray, tol: float) -> np.ndarray:
    out = prepared.solve(demands)
    ams = prepared.ams
    error = np.linalg.norm(out.u @ ams.B.T - ams.origin - demands, axis=1)
    return (error <= tol) & (out.flag == "")


def reach_scale(
    ams: AttainableMomentSet,
    directions: object,
    method: str,
    *,
    options: object = None,
    tol: float | None = None,
    rtol: float = BISECTION_RTOL,
) -> tuple[np.ndarray, np.ndarray]:
    """Largest t with the demand ``t d`` met, for each direction d, and the AMS boundary scale.

    Parameters
    ----------
    ams : AttainableMomentSet
    directions : array_like, shape (n, k)
        Directions relative to the origin; need not be unit length.
    method : str
        Allocator method name.
    options : optional
        The method's options.
    tol : float, optional
        Moment error counted as met (default ``1e-6 * ams.size``).
    rtol : float
        Bisection stops when the bracket is below ``rtol * lambda(d)``.

    Returns
    -------
    rho : ndarray, shape (n,)
        Largest verified-met t, in [0, lambda(d)], within ``rtol * lambda``
        below the true value (for a reachable set star-shaped from the origin).
    lam : ndarray, shape (n,)
        The AMS boundary scale lambda(d).
    """
    prepared = Prepared(ams, method, options)
    d = as_directions(directions, ams.k)
    tol = default_tol(ams, tol)
    rtol = as_finite_float(rtol, "rtol")
    if not 0.0 < rtol < 1.0:
        raise InputError(f"rtol must be in (0, 1); got {rtol:.6g}")
    lam = boundary_scale(ams, d)
    n = d.shape[0]
    rho = np.zeros(n)
    at_boundary = _met(prepared, d * lam[:, None], tol)
    rho[at_boundary] = lam[at_boundary]
    todo = np.flatnonzero(~at_boundary & (lam > 0.0))
    if todo.size:
        at_zero = _met(prepared, np.zeros((todo.size, ams.k)), tol)
        todo = todo[at_zero]
    lo = np.zeros(n)
    hi = lam.copy()
    steps = max(1, math.ceil(math.log2(1.0 / rtol)))
    for _ in range(steps):
        if todo.size == 0:
            break
        mid = 0.5 * (lo[todo] + hi[todo])
        ok = _met(prepared, d[todo] * mid[:, None], tol)
        lo[todo] = np.where(ok, mid, lo[todo])
        hi[todo] = np.where(ok, hi[todo], mid)
        todo = todo[(hi[todo] - lo[todo]) > rtol * lam[todo]]
    rest = ~at_boundary
    rho[rest] = lo[rest]
    return rho, lam


def _chebyshev_centre(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    from scipy.optimize import linprog

    k = A.shape[1]
    norms = np.linalg.norm(A, axis=1)
    c = np.zeros(k + 1)
    c[-1] = -1.0
    res = linprog(c, A_ub=np.hstack([A, norms[:, None]]), b_ub=b, bounds=[(None, None)] * k + [(0.0, None)], method="highs")
    if res.status != 0:
        return np.zeros(k), 0.0
    return res.x[:k], float(res.x[-1])


def linear_region_volume(ams: AttainableMomentSet, P: np.ndarray, u_ref: np.ndarray) -> float:
    """Volume of ``{d : u_min <= u_ref + P d <= u_max}`` (moment units^k).

    Parameters
    ----------
    ams : AttainableMomentSet
    P : ndarray, shape (m, k)
        The linear allocation law.
    u_ref : ndarray, shape (m,)

    Returns
    -------
    float
        0 when the region has no interior.
    """
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    A = np.vstack([P, -P])
    b = np.concatenate([ams.u_max - u_ref, u_ref - ams.u_min])
    keep = np.linalg.norm(A, axis=1) > 0.0
    if np.any(b[~keep] < 0.0):
        return 0.0
    A, b = A[keep], b[keep]
    centre, radius = _chebyshev_centre(A, b)
    if radius <= 1e-12 * max(ams.size, 1e-300):
        return 0.0
    hs = HalfspaceIntersection(np.hstack([A, -b[:, None]]), centre)
    return float(ConvexHull(hs.intersections).volume)


def coverage(
    ams: AttainableMomentSet,
    method: str,
    *,
    options: object = None,
    label: str | None = None,
    mode: str = "auto",
    n_directions: int = 2000,
    seed: int | np.random.Generator | None = 0,
    tol: float | None = None,
    rtol: float = BISECTION_RTOL,
) -> CoverageResult:
    """Share of the AMS volume that an allocator meets with zero error.

    Parameters
    ----------
    ams : AttainableMomentSet
        Must be full-dimensional (a volume ratio of a flat set is undefined).
    method : str
        Allocator method name (:data:`alloc.allocation.ALLOCATOR_METHODS`).
    options : optional
        The method's options.
    label : str, optional
        Name stored in the result (default the method name).
    mode : {"auto", "exact", "rays", "points"}
        ``"auto"``: exact where available (pinv/wpinv: the saturation-free
        linear region; direct: 1), rays for a reached set known to be
        star-shaped, else points (module docstring).  ``"exact"``: raise if
        not available.  ``"rays"``: the ray estimate for every method
        (which assumes a star-shaped reached set).  ``"points"``: the point
        estimate for every method.
    n_directions : int
        Directions of the ray estimate; the point estimate draws
        ``POINTS_PER_DIRECTION`` (20) times as many points.
    seed : int or numpy.random.Generator, optional
        Seed of the directions (and of the points' radii).
    tol : float, optional
        Moment error counted as met (default ``1e-6 * ams.size``).
    rtol : float
        Bisection tolerance on t relative to lambda(d).

    Returns
    -------
    CoverageResult

    Raises
    ------
    FlatSetError
        For a flat set.
    InputError
        ``mode="exact"`` for a method without a closed form, bad mode or counts.
    """
    record = check_method(method)
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    if mode not in COVERAGE_MODES:
        raise InputError(f"mode must be one of {', '.join(COVERAGE_MODES)}; got {mode!r}")
    if ams.is_flat:
        raise FlatSetError(f"coverage needs a full-dimensional set; this one is flat (rank {ams.rank} < {ams.k})")
    name = method if label is None else str(label)
    tol_value = default_tol(ams, tol)
    volume = ams.volume
    reach = record.reach
    closed = reach in ("linear-region", "whole-set")
    if mode == "exact" and not closed:
        raise InputError(
            f"method {method!r} has no closed-form coverage; closed forms exist for "
            f"{', '.join(n for n, r in ALLOCATORS.items() if r.reach in ('linear-region', 'whole-set'))}: "
            "use mode='points' or 'rays'"
        )
    if mode in ("auto", "exact") and closed:
        if reach == "whole-set":
            return CoverageResult(name, 1.0, True, reach, 0.0, 0, "by-construction", volume, volume, tol_value, 0.0)
        prepared = Prepared(ams, method, options)
        prob = prepared.problem
        P = weighted_pinv(prob.B, prob.weights)
        reached = linear_region_volume(ams, P, prob.u_ref)
        return CoverageResult(
            name, reached / volume, True, reach, 0.0, 0, "linear-region", reached, volume, tol_value, 0.0
        )
    as_count(n_directions, "n_directions", minimum=2)
    k = ams.k
    if mode == "points" or (mode == "auto" and reach == "unknown"):
        n = int(n_directions) * POINTS_PER_DIRECTION
        rng = np.random.default_rng(seed)
        d = uniform_directions(n, k, seed=rng)
        lam = boundary_scale(ams, d)
        t = lam * rng.uniform(0.0, 1.0, n) ** (1.0 / k)
        met = _met(Prepared(ams, method, options), d * t[:, None], tol_value)
        b = lam**k
        a = np.where(met, b, 0.0)
        how, bisection = "points", 0.0
    else:
        d = uniform_directions(int(n_directions), k, seed=seed)
        rho, lam = reach_scale(ams, d, method, options=options, tol=tol_value, rtol=rtol)
        a = rho**k
        b = lam**k
        n = d.shape[0]
        how, bisection = "rays", float(rtol)
    ratio = float(np.sum(a) / np.sum(b))
    se = float(np.sqrt(np.var(a - ratio * b, ddof=1) / n) / np.mean(b))
    return CoverageResult(name, ratio, False, reach, se, n, how, ratio * volume, volume, tol_value, bisection)
