"""The searched worst direction of eq. 32: the margin along directions from the H-representations, and its minimum.

The margin ``m(d) = (a_AMS - a_RMS) / a_AMS`` (Söpper et al. 2021, eq. 29-32)
along any direction, from three gauges ``g(d) = max_j n_j . d / b_j`` (the
AMS's and the disturbance hull's facets pre-divided by their offsets, one
product and one max; ``a = 1 / g``) and eq. 29 in closed form, no LPs:
:func:`margin_parts` for a batch of directions, :class:`_Gauge` and
:func:`_hull_hrep` for the pieces.  :func:`worst_margin_direction` minimises
m over all directions by a dense start and local refinement; the grid-free
bounds on that minimum from exact containment are in
:mod:`alloc.controllability.containment`.

H-representation convention everywhere: ``normals @ (x - origin) <= offsets``
(one row per facet), and every direction here is relative to the AMS's
``origin`` (for the RMS: deviations from hover, Δn_z = n_z - 1 in 1, angular
accelerations in rad/s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._helpers import finite_or_none, readonly
from .._result import Result
from .._ties import SEARCH_TIE_RTOL, tolerant_argmin, tolerant_smallest
from .._tolerances import FACING_TOL
from .._validate import as_count, as_directions, as_vector
from ..errors import InputError, ShapeError
from ..geometry import zonotope as zt
from ..geometry.ams import AttainableMomentSet
from ..geometry.directions import uniform_directions
from ..geometry.hull import PointHull
from ..rays import boundary_scale
from .containment import CHUNK_ELEMENTS, _check_positive

__all__ = ["WorstDirection", "margin_parts", "worst_margin_direction"]


# --------------------------------------------------------------------------- margins along directions
class _Gauge:
    """``g(d) = max_j n_j . d / b_j`` of ``normals @ x <= offsets`` (ray scale ``1 / g``), precomputed.

    Zero-offset rows give ``g = inf`` where ``n . d > FACING_TOL |d|`` (the
    ray leaves at once), as in :func:`alloc.geometry.zonotope.ray_scale_hrep`.
    """

    def __init__(self, normals: np.ndarray, offsets: np.ndarray) -> None:
        positive = offsets > 0
        self.scaled = np.ascontiguousarray((normals[positive] / offsets[positive, None]).T)  # (k, F+)
        self.zero = np.ascontiguousarray(normals[~positive].T)  # (k, F0)
        self.has_positive = bool(np.any(positive))

    def batch(self, d: np.ndarray) -> np.ndarray:
        """Gauge of each row of ``d`` (n, k); chunked so the block stays at most CHUNK_ELEMENTS floats."""
        n = d.shape[0]
        g = np.zeros(n)
        step = max(1, CHUNK_ELEMENTS // max(self.scaled.shape[1], 1))
        if self.has_positive:
            for start in range(0, n, step):
                g[start : start + step] = np.max(zt.thin_matmul(d[start : start + step], self.scaled), axis=1)
        if self.zero.shape[1]:
            leaves = np.any(zt.thin_matmul(d, self.zero) > FACING_TOL * np.linalg.norm(d, axis=1)[:, None], axis=1)
            g = np.where(leaves, np.inf, g)
        return g

    def one(self, d: np.ndarray) -> float:
        """Gauge of one direction (k,)."""
        g = float(np.max(d @ self.scaled)) if self.has_positive else 0.0
        if self.zero.shape[1] and float(np.max(d @ self.zero)) > FACING_TOL * float(np.linalg.norm(d)):
            return math.inf
        return g


def _hull_hrep(hull: PointHull) -> tuple[np.ndarray, np.ndarray]:
    """The hull's H-representation lifted to the full coordinates, ``N x <= b`` (x relative to its origin).

    A flat hull gets the ±w equality rows (offset 0) of the complement of its
    span, as :class:`AttainableMomentSet` does, so directions leaving the span
    get λ = 0 like :meth:`PointHull.ray_scale`.
    """
    Q = hull.basis
    k, r = Q.shape
    lifted = hull.normals @ Q.T if r else np.zeros((0, k))
    if r < k:
        comp = np.linalg.svd(np.eye(k) - Q @ Q.T)[0][:, : k - r]
        lifted = np.concatenate([lifted, comp.T, -comp.T])
        offsets = np.concatenate([hull.offsets, np.zeros(2 * (k - r))])
    else:
        offsets = np.asarray(hull.offsets, float)
    return lifted, offsets


def _margin_from_gauges(g_a: np.ndarray, g_d: np.ndarray, g_m: np.ndarray) -> np.ndarray:
    """Eq. 32 from the three gauges: ``1 - g_A (1/g_D + 1/g_M)``; ``-inf`` where nothing is attainable."""
    with np.errstate(divide="ignore", invalid="ignore"):
        a_r = np.where(g_d > 0, 1.0 / g_d, np.inf) + 1.0 / g_m
        m = 1.0 - g_a * a_r
    return np.where(np.isinf(g_a), -np.inf, m)


def _check_search_inputs(
    ams: object, hull: object, maneuver_half_widths: object, scales: object
) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    if not isinstance(hull, PointHull):
        raise InputError(f"hull must be an alloc.geometry.hull.PointHull; got {type(hull).__name__}")
    k = ams.k
    if hull.basis.shape[0] != k:
        raise ShapeError(f"hull lives in R^{hull.basis.shape[0]}; expected R^{k} like the AMS")
    w = as_vector(maneuver_half_widths, "maneuver_half_widths", k)
    _check_positive(w, "maneuver_half_widths")
    s = as_vector(scales, "scales", k)
    _check_positive(s, "scales")
    return w, s


def margin_parts(
    ams: AttainableMomentSet, hull: PointHull, maneuver_half_widths: object, directions: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 29-32 along each direction, vectorised over the H-representations (no LPs).

    Parameters
    ----------
    ams : AttainableMomentSet
    hull : PointHull
        Hull of the disturbance points, built with the AMS's origin as its
        reference point (both relative to hover in the RMS).
    maneuver_half_widths : array_like, shape (k,)
        Maneuver limits, > 0 (Δn_z in 1, rates in rad/s²).
    directions : array_like, shape (n, k) or (k,)
        Query directions (channel units); need not be unit length.

    Returns
    -------
    margin : ndarray, shape (n,)
        ``(a_AMS - a_RMS) / a_AMS``; ``-inf`` where ``a_AMS = 0``.
    a_disturbance, a_maneuver, a_attainable : ndarray, shape (n,)
        Ray scales of the hull, the maneuver box (eq. 29) and the AMS, in
        units of each row's length.
    """
    w, _ = _check_search_inputs(ams, hull, maneuver_half_widths, np.ones(ams.k))
    d = as_directions(directions, ams.k)
    g_a = _Gauge(ams.normals, ams.offsets).batch(d)
    g_d = _Gauge(*_hull_hrep(hull)).batch(d)
    g_m = np.max(np.abs(d) / w, axis=1)
    with np.errstate(divide="ignore"):
        a_a = np.where(g_a > 0, 1.0 / g_a, np.inf)
        a_d = np.where(g_d > 0, 1.0 / g_d, np.inf)
    return _margin_from_gauges(g_a, g_d, g_m), a_d, 1.0 / g_m, a_a


# --------------------------------------------------------------------------- worst direction
@dataclass(frozen=True, repr=False)
class WorstDirection(Result):
    """The direction of smallest eq.-32 margin found by :func:`worst_margin_direction`, with its parts.

    Attributes
    ----------
    direction : ndarray, shape (k,)
        Unit direction in channel units (Δn_z in 1, rates in rad/s²), relative
        to hover.
    margin : float
        ``(a_attainable - a_disturbance - a_maneuver) / a_attainable`` there.
    a_disturbance, a_maneuver, a_attainable : float
        Ray scales there (``PointHull.ray_scale``, eq. 29,
        :func:`alloc.rays.boundary_scale`), in the channels' units.
    n_evaluations : int
        Directions evaluated in all (dense start plus refinement).
    start_margin : float
        The smallest margin among the dense start directions (before refinement).
    n_starts : int
        Number of start directions (uniform plus given).
    tied_directions : ndarray, shape (t, k)
        Other directions the search found with the same margin (within 1e-9
        relative): a mirror-symmetric set's twin of the reported one (which is
        the lexicographically smallest of them, :mod:`alloc._ties`); unit
        vectors, t = 0 when none tied.
    """

    _summary_fields = ("margin", "n_evaluations")

    direction: np.ndarray
    margin: float
    a_disturbance: float
    a_maneuver: float
    a_attainable: float
    n_evaluations: int
    start_margin: float
    n_starts: int
    tied_directions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def a_required(self) -> float:
        """``a_RMS = a_disturbance + a_maneuver`` (eq. 30)."""
        return self.a_disturbance + self.a_maneuver

    def to_dict(self, *, channels: tuple[str, ...] | None = None) -> dict[str, object]:
        """JSON-ready record; with ``channels`` the direction is a name-to-value mapping."""
        d = [float(v) for v in self.direction]
        if channels is not None:
            if len(channels) != len(d):
                raise ShapeError(f"channels has {len(channels)} names; expected {len(d)} (one per component)")
            direction: object = dict(zip(channels, d))
        else:
            direction = d
        return {
            "direction": direction,
            "margin": finite_or_none(self.margin),
            "a_disturbance": finite_or_none(self.a_disturbance),
            "a_maneuver": float(self.a_maneuver),
            "a_required": finite_or_none(self.a_required),
            "a_attainable": float(self.a_attainable),
            "n_evaluations": int(self.n_evaluations),
            "start_margin": finite_or_none(self.start_margin),
            "n_starts": int(self.n_starts),
            "tied_directions": [dict(zip(channels, map(float, t))) if channels is not None else [float(v) for v in t]
                                for t in self.tied_directions],
        }


def _sphere_spacing(n: int, k: int) -> float:
    """Typical angle between neighbours of n uniform points on the unit sphere of R^k [rad]."""
    area = 2.0 * math.pi ** (k / 2.0) / math.gamma(k / 2.0)
    return min(0.5, (area / n) ** (1.0 / (k - 1)))


def _pick_starts(x: np.ndarray, m: np.ndarray, count: int, separation: float) -> list[int]:
    """The ``count`` best rows of x (unit, scaled coordinates), each at least ``separation`` rad from the others."""
    # tied margins (mirror directions) in index order, not in rounding order
    order = tolerant_smallest(m, max(50 * count, count))
    chosen: list[int] = []
    cos_sep = math.cos(separation)
    for i in order:
        if not chosen or np.max(x[chosen] @ x[i]) < cos_sep:
            chosen.append(int(i))
        if len(chosen) == count:
            break
    return chosen


def _snap_to_vertex(hn: np.ndarray, hb: np.ndarray, size: float, d: np.ndarray) -> list[np.ndarray]:
    """Hull vertices near the ray of d: the vertex of the facets active where the ray leaves the hull.

    With x the boundary point along d and A the facets tight at x (relative
    slack at most 1e-12 ... 1e-6): if A has rank k, its vertex; if rank k - 1
    (x on an edge), the two ends of that edge.  Lower ranks (x inside a 2-face
    or a facet) give nothing.  Only vertices inside the hull (to 1e-9 of its
    size) are returned.
    """
    k = d.size
    if hn.shape[0] < k or not np.all(hb > 0):
        return []
    g = float(np.max(hn @ d / hb))
    if g <= 0:
        return []
    x = d / g
    slack = (hb - hn @ x) / hb
    out: list[np.ndarray] = []
    for rel in (1e-12, 1e-10, 1e-8, 1e-6):
        act = np.flatnonzero(slack <= rel)
        if act.size < k - 1:
            continue
        sub = hn[act]
        _, sv, vt = np.linalg.svd(sub)
        rank = int(np.sum(sv > 1e-9 * sv[0]))
        if rank == k:
            ends = [np.linalg.lstsq(sub, hb[act], rcond=None)[0]]
        elif rank == k - 1:
            x0 = x - np.linalg.pinv(sub) @ (sub @ x - hb[act])  # onto the edge's line
            e = vt[k - 1]
            ends = []
            for step in (e, -e):
                rate = hn @ step
                room = hb - hn @ x0
                ahead = rate > 1e-12
                ahead[act] = False
                if np.any(ahead):
                    ends.append(x0 + float(np.min(room[ahead] / rate[ahead])) * step)
        else:
            continue
        out.extend(v for v in ends if np.max(hn @ v - hb) <= 1e-9 * size and np.linalg.norm(v) > 0)
    return out


def _worst_and_twins(candidates: list[tuple[float, np.ndarray]]) -> tuple[np.ndarray, list[np.ndarray]]:
    """The candidate of smallest margin; among margins tied within SEARCH_TIE_RTOL, the lexicographically smallest direction.

    Mirror-symmetric sets have worst directions in mirror pairs whose margins
    agree to rounding; the pick must not follow the last bits.  Directions
    are compared component by component in channel order, components within
    1e-6 of each other counting as equal (both are unit vectors found by the
    same search); the first component that differs decides, smaller first.
    Returns the chosen direction and the other tied ones (distinct by more
    than 1e-6 in some component), its twins.
    """
    margins = np.array([c[0] for c in candidates])
    finite = np.isfinite(margins)
    best = float(np.min(margins))
    if not np.isfinite(best):
        return candidates[int(np.argmin(margins))][1], []
    tied = [c[1] for c, ok in zip(candidates, finite) if ok and c[0] - best <= SEARCH_TIE_RTOL * max(abs(best), 1.0)]

    def key_less(a: np.ndarray, b: np.ndarray) -> bool:
        for ai, bi in zip(a, b):
            if abs(ai - bi) > 1e-6:
                return bool(ai < bi)
        return False

    chosen = tied[0]
    for cand in tied[1:]:
        if key_less(cand, chosen):
            chosen = cand
    twins: list[np.ndarray] = []
    for cand in tied:
        if np.max(np.abs(cand - chosen)) > 1e-6 and all(np.max(np.abs(cand - t)) > 1e-6 for t in twins):
            twins.append(cand)
    return chosen, twins


def worst_margin_direction(
    ams: AttainableMomentSet,
    hull: PointHull,
    maneuver_half_widths: object,
    scales: object,
    *,
    start_directions: object = None,
    n_start: int = 20_000,
    n_refine: int = 8,
    seed: int | np.random.Generator = 0,
) -> WorstDirection:
    """The direction of smallest eq.-32 margin ``m(d) = (a_AMS - a_D - a_M) / a_AMS``, searched.

    The margin is homogeneous of degree 0 in d, so the search runs over
    ``d = scales * x`` without a sphere constraint:

    1. dense start: ``n_start`` x uniform on the unit sphere (directions
       uniform on the scaled sphere, as in the paper's direction grids), plus
       ``start_directions``, all evaluated at once;
    2. the ``n_refine`` best starts that are at least one start spacing apart
       are refined by Nelder-Mead in a gnomonic chart around each
       (``x = x0 + E t``, E an orthonormal basis of x0's complement; k - 1
       unknowns), restarted once from its result;
    3. each refined result is snapped to the hull vertex whose facets are
       active there (or to the ends of the hull edge it lies on), when that is
       no worse: the worst direction usually points at a hull vertex, where
       a_D peaks and Nelder-Mead tends to stall on a ridge next to it.

    Every evaluation uses the H-representations (the AMS's and the hull's
    facets pre-divided by their offsets, one product and one max) and eq. 29
    in closed form; no LPs.  The reported parts are recomputed at the answer
    with :func:`alloc.rays.boundary_scale`, :meth:`PointHull.ray_scale` and
    eq. 29.

    Parameters
    ----------
    ams : AttainableMomentSet
        ``ams.normals @ (x - ams.origin) <= ams.offsets``.
    hull : PointHull
        Hull of the disturbance points with the AMS's origin as its reference
        point (in the RMS both are relative to hover).
    maneuver_half_widths : array_like, shape (k,)
        Maneuver limits, > 0 (Δn_z in 1, rates in rad/s²).
    scales : array_like, shape (k,)
        Channel scales of the search coordinates, > 0 (the requirement's
        query-direction scales).
    start_directions : array_like, shape (n, k), optional
        Extra start directions (channel units), e.g. the RMS query grid or
        the disturbance points.
    n_start : int, optional
        Number of uniform start directions, >= 1.
    n_refine : int, optional
        Number of starts refined, >= 0 (0: the best start is the answer).
    seed : int or numpy.random.Generator, optional
        Seed of the uniform starts.

    Returns
    -------
    WorstDirection

    Raises
    ------
    InputError, ShapeError, NonFiniteError
        For malformed inputs (the message names the argument).
    """
    from scipy.optimize import (
        minimize,  # on use: keeps ``import alloc.controllability.worst_direction`` light
    )

    w, s = _check_search_inputs(ams, hull, maneuver_half_widths, scales)
    k = ams.k
    n_start = as_count(n_start, "n_start", minimum=1)
    n_refine = as_count(n_refine, "n_refine", minimum=0)

    g_ams = _Gauge(ams.normals, ams.offsets)
    hn, hb = _hull_hrep(hull)
    g_hull = _Gauge(hn, hb)
    inv_w = 1.0 / w

    x = uniform_directions(n_start, k, seed=seed)
    if start_directions is not None:
        extra = as_directions(start_directions, k, "start_directions") / s
        x = np.vstack([x, extra / np.linalg.norm(extra, axis=1)[:, None]])
    d = x * s
    m = _margin_from_gauges(g_ams.batch(d), g_hull.batch(d), np.max(np.abs(d) * inv_w, axis=1))
    n_eval = x.shape[0]
    i0 = tolerant_argmin(m)
    start_margin = float(m[i0])
    candidates: list[tuple[float, np.ndarray]] = [(start_margin, x[i0].copy())]

    def margin_one(xv: np.ndarray) -> float:
        dv = s * xv
        g_a = g_ams.one(dv)
        if math.isinf(g_a):
            return -math.inf
        g_d = g_hull.one(dv)
        a_d = 1.0 / g_d if g_d > 0 else math.inf
        return 1.0 - g_a * (a_d + 1.0 / float(np.max(np.abs(dv) * inv_w)))

    if math.isfinite(start_margin) and n_refine > 0 and k >= 2:
        spacing = _sphere_spacing(x.shape[0], k)
        for i in _pick_starts(x, m, n_refine, spacing):
            x0 = x[i]
            E = np.linalg.svd(np.eye(k) - np.outer(x0, x0))[0][:, : k - 1]
            calls = [0]

            def f(t: np.ndarray, x0: np.ndarray = x0, E: np.ndarray = E, calls: list[int] = calls) -> float:
                calls[0] += 1
                return margin_one(x0 + E @ t)

            t = np.zeros(k - 1)
            for size in (0.5 * spacing, 1e-4):
                simplex = np.vstack([t, t + size * np.eye(k - 1)])
                res = minimize(
                    f, t, method="Nelder-Mead",
                    options={"initial_simplex": simplex, "xatol": 1e-11, "fatol": 1e-14, "maxiter": 2000 * (k - 1)},
                )
                t = res.x
            n_eval += calls[0]
            local_x = x0 + E @ t
            local_m = margin_one(local_x)
            # 3. snap to the hull vertex active there (kept only when no worse).
            for v in _snap_to_vertex(hn, hb, max(hull.size, 1e-300), s * local_x):
                cand = v / s
                val = margin_one(cand)
                n_eval += 1
                if val <= local_m:
                    local_m, local_x = val, cand
            candidates.append((local_m, local_x / np.linalg.norm(local_x)))

    best_x, twin_x = _worst_and_twins(candidates)
    direction = s * best_x
    direction = direction / np.linalg.norm(direction)
    twins = np.array([t / np.linalg.norm(t) for t in (s * x for x in twin_x)]).reshape(-1, k)
    a_a = float(boundary_scale(ams, direction[None, :])[0])
    a_d = float(hull.ray_scale(direction[None, :])[0])
    a_m = float(1.0 / np.max(np.abs(direction) * inv_w))
    a_r = a_d + a_m
    margin = (a_a - a_r) / a_a if a_a > 0 else -math.inf
    return WorstDirection(
        direction=readonly(direction),
        margin=float(margin),
        a_disturbance=a_d,
        a_maneuver=a_m,
        a_attainable=a_a,
        n_evaluations=int(n_eval),
        start_margin=start_margin,
        n_starts=int(x.shape[0]),
        tied_directions=readonly(twins),
    )
