"""Exact containment of required sets in the attainable moment set, by support functions.

The RMS paper (Söpper et al. 2021, eq. 29-32) checks controllability along a
finite grid of query directions: ``a_AMS(d) >= a_RMS,D(d) + a_RMS,M(d)``.  A
grid can miss a thin failing band between its directions.  This module
answers the question without directions.

A convex set S lies in the AMS ``{x : N (x - origin) <= b}`` exactly when
``h_S(n_j) <= b_j`` for every facet j, with h_S the support function.  The
largest s >= 0 with ``s S`` inside is ``min_j b_j / h_S(n_j)`` over the facets
with ``h_S(n_j) > 0``; the facet and the point (and box corner) that attain it
are the certificate.  Support functions: ``h_D(n) = max_p n . p`` for the
hull of the disturbance points, ``h_M(n) = sum_i |n_i| h_i`` for the
maneuver box of half-widths h, ``h_{D ⊕ M} = h_D + h_M``.

How the scales relate to the margin ``m(d) = (a_AMS - a_RMS) / a_AMS`` of
eq. 32 (D, M and the AMS convex and containing the origin; all three are
star-shaped with radial functions a_D, a_M, a_AMS; the searched minimum of m
is :mod:`alloc.controllability.worst_direction`):

* with the origin among the disturbance points (the hover point, as in the
  RMS), ``disturbance_scale = min_d a_AMS(d) / a_D(d)`` exactly, so
  ``min_d m(d) <= min_d (1 - a_D/a_AMS) = 1 - 1/disturbance_scale``: a
  disturbance point outside the AMS (scale < 1) always means a direction with
  a negative margin (the direction of that point).
* The paper's RMS along d reaches ``a_D(d) + a_M(d)``, a point of the
  Minkowski sum D ⊕ M, so ``min_d m(d) >= 1 - 1/required_scale``.
  ``required_scale >= 1`` (the whole sum inside) is the stricter criterion and
  implies eq. 31 in every direction; eq. 31 can hold while the sum is not
  inside.

H-representation convention everywhere: ``normals @ (x - origin) <= offsets``
(one row per facet), and every point here is relative to the AMS's ``origin``
(for the RMS: deviations from hover, Δn_z = n_z - 1 in 1, angular
accelerations in rad/s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._helpers import finite_or_none, readonly
from .._result import Result
from .._ties import tied_with, tolerant_argmax, tolerant_argmin
from .._tolerances import SUPPORT_TOL
from .._validate import as_count, as_matrix, as_points, as_vector
from ..errors import InputError, OriginOutsideError
from ..geometry.ams import AttainableMomentSet

__all__ = [
    "CHUNK_ELEMENTS",
    "OUTSIDE_TOL",
    "SUPPORT_TOL",
    "Binding",
    "ContainmentResult",
    "containment_scale",
    "exact_containment",
    "support_of_box",
    "support_of_points",
]

#: A point counts as outside when it violates some facet by more than this fraction of ``ams.size``.
OUTSIDE_TOL = 1e-12
#: Elements of one point-by-facet block in the support computations (bounds memory for large p·f).
CHUNK_ELEMENTS = 65_536


# --------------------------------------------------------------------------- validation helpers
def _check_normals_points(normals: object, points: object, points_name: str) -> tuple[np.ndarray, np.ndarray]:
    n = as_matrix(normals, "normals")
    p = as_points(points, n.shape[1], points_name)
    return n, p


def _check_positive(values: np.ndarray, name: str) -> None:
    bad = np.flatnonzero(~(values > 0))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{name} must be positive; {name}[{i}] is {float(values[i])!r}; expected every entry > 0")


def _power_of_two_above(x: float) -> float:
    """The power of two 2^e with ``1 <= x / 2^e < 2`` when ``x >= 2``, else 1.0 (the divisor of the scaled arithmetic).

    At most 2^1023 (representable), and it brings ``x`` below 2.
    """
    if not x >= 2.0:
        return 1.0
    return math.ldexp(1.0, math.frexp(x)[1] - 1)


# --------------------------------------------------------------------------- support functions
def support_of_points(
    normals: object, points: object, *, chunk_elements: int = CHUNK_ELEMENTS
) -> tuple[np.ndarray, np.ndarray]:
    """Support function of the convex hull of a point cloud, ``h_D(n) = max_p n . p``, per normal.

    Parameters
    ----------
    normals : array_like, shape (f, k)
        Query normals, one per row (any length; the AMS's unit facet normals
        in the usual use).
    points : array_like, shape (p, k)
        The points, p >= 1, in the same coordinates as the half-spaces they
        are tested against (for an AMS: relative to ``ams.origin``).
    chunk_elements : int, optional
        Largest number of point-by-normal products held at once; the points
        are processed in blocks so memory stays bounded for large p·f.

    Returns
    -------
    h : ndarray, shape (f,)
        ``max_p n_j . p`` (units of the points times those of the normals).
    argmax : ndarray of intp, shape (f,)
        Index of a point attaining each maximum (the first one on ties).

    Raises
    ------
    ShapeError, NonFiniteError
        For malformed inputs (the message names the argument).
    """
    n, p = _check_normals_points(normals, points, "points")
    return _support_of_points(n, p, as_count(chunk_elements, "chunk_elements", minimum=1))


def _support_of_points(n: np.ndarray, p: np.ndarray, chunk: int) -> tuple[np.ndarray, np.ndarray]:
    f = n.shape[0]
    h = np.full(f, -np.inf)
    arg = np.zeros(f, dtype=np.intp)
    step = max(1, chunk // max(f, 1))
    rows = np.arange(f)
    for start in range(0, p.shape[0], step):
        block = n @ p[start : start + step].T  # (f, c), facets as rows
        idx = np.argmax(block, axis=1)
        best = block[rows, idx]
        better = best > h
        h = np.where(better, best, h)
        arg = np.where(better, idx + start, arg)
    return h, arg


def support_of_box(normals: object, half_widths: object) -> tuple[np.ndarray, np.ndarray]:
    """Support function of the centred box ``|x_i| <= h_i``: ``h_M(n) = sum_i |n_i| h_i``, per normal.

    Parameters
    ----------
    normals : array_like, shape (f, k)
        Query normals, one per row.
    half_widths : array_like, shape (k,)
        Half-widths of the box, >= 0 (for the maneuver box of eq. 29: the
        maneuver limits, Δn_z in 1 and rates in rad/s²).

    Returns
    -------
    h : ndarray, shape (f,)
        ``sum_i |n_i| h_i``.
    corner : ndarray, shape (f, k)
        The corner ``sign(n) * h`` attaining each maximum, with sign 0
        taken as + (so every corner is a vertex of the box).

    Raises
    ------
    ShapeError, NonFiniteError, InputError
        For malformed inputs or a negative half-width.
    """
    n = as_matrix(normals, "normals")
    w = as_vector(half_widths, "half_widths", n.shape[1])
    bad = np.flatnonzero(w < 0)
    if bad.size:
        i = int(bad[0])
        raise InputError(f"half_widths must be non-negative; half_widths[{i}] is {float(w[i])!r}; expected >= 0")
    return _support_of_box(n, w)


def _support_of_box(n: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    corner = np.where(n < 0, -w, w)
    return np.abs(n) @ w, corner


# --------------------------------------------------------------------------- containment scale
def containment_scale(
    normals: object, offsets: object, support: object, *, support_tol: float = 0.0
) -> tuple[float, int]:
    """Largest s >= 0 with ``s S ⊆ {x : normals @ x <= offsets}``, from the support values of S.

    ``s = min over facets with h_j > support_tol of b_j / h_j``.  Facets with
    ``h_j <= support_tol`` never bind (S does not reach out of them however it
    is scaled).  A facet with ``b_j = 0`` and ``h_j > support_tol`` (the
    reference point on the boundary, or an equality row of a flat set, with S
    leaving through it) gives exactly 0.

    Parameters
    ----------
    normals : array_like, shape (f, k)
        Facet normals of the H-representation ``normals @ x <= offsets``
        (x relative to the reference point); used for the shape check.
    offsets : array_like, shape (f,)
        Facet offsets, >= 0.
    support : array_like, shape (f,)
        ``h_S(normals[j])`` for each facet, e.g. from :func:`support_of_points`
        (plus :func:`support_of_box` for a Minkowski sum).
    support_tol : float, optional
        Support values at most this count as 0 (default 0: only exact zeros
        and negative values are ignored).

    Returns
    -------
    scale : float
        s; ``inf`` when no facet has ``h_j > support_tol`` (S is the reference
        point alone, or lies in the intersection of the facets' inner sides
        whatever its size).
    facet : int
        Index of the facet that attains s (the first one on ties), -1 when s
        is ``inf``.

    Raises
    ------
    OriginOutsideError
        If an offset is negative: the reference point x = 0 lies outside that
        facet, so no scaled copy of S containing it fits.  This is what
        :class:`alloc.geometry.ams.AttainableMomentSet` does for an origin
        outside the set (it snaps offsets within rounding of 0 to exactly 0,
        so its offsets are never negative).
    ShapeError, NonFiniteError
        For malformed inputs.
    """
    n = as_matrix(normals, "normals")
    b = as_vector(offsets, "offsets", n.shape[0])
    h = as_vector(support, "support", n.shape[0])
    tol = float(support_tol)
    if not (math.isfinite(tol) and tol >= 0):
        raise InputError(f"support_tol must be a finite number >= 0; got {support_tol!r}")
    return _containment_scale(b, h, tol)


def _containment_scale(b: np.ndarray, h: np.ndarray, tol: float) -> tuple[float, int]:
    negative = np.flatnonzero(b < 0)
    if negative.size:
        j = int(negative[np.argmin(b[negative])])
        raise OriginOutsideError(
            f"offsets[{j}] is {b[j]:.6g} < 0: the reference point lies outside that facet; "
            "expected offsets >= 0 (reference point inside the set or on its boundary)"
        )
    facing = h > tol
    if not np.any(facing):
        return math.inf, -1
    zero = np.flatnonzero(facing & (b == 0))
    if zero.size:
        return 0.0, int(zero[0])
    with np.errstate(over="ignore"):  # a ratio beyond the float range is not the minimum unless the true one is too
        ratio = np.where(facing, b / np.where(facing, h, 1.0), np.inf)
    j = tolerant_argmin(ratio)  # mirror facets tie: the first in facet order, not the one rounding favours
    return float(ratio[j]), j


# --------------------------------------------------------------------------- results

@dataclass(frozen=True, repr=False)
class Binding(Result):
    """The certificate of a containment scale: the facet and the point that attain it.

    The point ``scale * (point + maneuver_corner)`` (or ``scale * point``
    without a maneuver box) lies on the facet ``normal @ x = offset``, and any
    larger scale pushes it out; the facet is a row of ``ams.normals``.

    Attributes
    ----------
    scale : float
        The containment scale this record certifies.
    facet : int
        Row of ``ams.normals`` / ``ams.offsets``.
    normal : ndarray, shape (k,)
        The facet's unit outward normal.
    offset : float
        The facet's offset b, relative to ``ams.origin`` (channel units).
    point_index : int
        Index of the disturbance point attaining ``h_D(normal)``.
    point : ndarray, shape (k,)
        That point, relative to ``ams.origin`` (Δn_z in 1, rates in rad/s²).
    maneuver_corner : ndarray, shape (k,) or None
        The maneuver-box corner attaining ``h_M(normal)`` (required scale
        only; None for the disturbance scale).
    support_disturbance : float
        ``h_D(normal) = normal . point``.
    support_maneuver : float
        ``h_M(normal) = normal . maneuver_corner`` (0 for the disturbance scale).
    tied_facets : tuple of int
        The other facets whose scale ties with this one's within 1e-12
        relative (a mirror-symmetric set's twin facets), in facet order; the
        record names the first of them all (:mod:`alloc._ties`).
    """

    scale: float
    facet: int
    normal: np.ndarray
    offset: float
    point_index: int
    point: np.ndarray
    maneuver_corner: np.ndarray | None
    support_disturbance: float
    support_maneuver: float
    tied_facets: tuple[int, ...] = ()

    @property
    def support(self) -> float:
        """Support value of the tested set on the facet: ``support_disturbance + support_maneuver``."""
        return self.support_disturbance + self.support_maneuver

    def _science(self) -> dict[str, object]:
        """JSON-ready record: plain floats and lists, SI channel units, ``None`` for infinity."""
        return {
            "scale": finite_or_none(self.scale),
            "facet": int(self.facet),
            "normal": [float(v) for v in self.normal],
            "offset": float(self.offset),
            "point_index": int(self.point_index),
            "point": [float(v) for v in self.point],
            "maneuver_corner": None if self.maneuver_corner is None else [float(v) for v in self.maneuver_corner],
            "support_disturbance": float(self.support_disturbance),
            "support_maneuver": float(self.support_maneuver),
            "support": float(self.support),
            "tied_facets": [int(j) for j in self.tied_facets],
        }


@dataclass(frozen=True, repr=False)
class ContainmentResult(Result):
    """Exact containment of the disturbance hull D and of D ⊕ M (maneuver box) in the AMS.

    All coordinates are relative to ``ams.origin`` (deviations from hover; Δn_z
    in 1, rates in rad/s²).

    Attributes
    ----------
    disturbance_scale : float
        Largest s with ``s D ⊆ AMS``: ``min_j b_j / h_D(n_j)``.  ``< 1`` means
        some disturbance point lies outside.  ``inf`` when every point is the
        origin.
    required_scale : float
        Largest s with ``s (D ⊕ M) ⊆ AMS``: ``min_j b_j / (h_D(n_j) + h_M(n_j))``.
    disturbance_binding, required_binding : Binding or None
        The facet, point (and corner) attaining each scale; None where the
        scale is ``inf``.
    outside_mask : ndarray of bool, shape (p,)
        Points with ``max_j (n_j . p - b_j) > tol * ams.size`` (read-only).
    point_scales : ndarray, shape (p,)
        Each point's own scale ``1 / max_j (n_j . p / b_j)`` (the largest s with
        ``s p`` inside; 0 when it leaves through a zero-offset facet, ``inf``
        for the origin).  Their minimum is ``disturbance_scale`` (to an ulp).
    worst_point_index : int
        The most-outside point: largest violation ``max_j (n_j . p - b_j)``.
    worst_point_violation : float
        That violation (channel units; <= 0 when every point is inside).
    worst_point_scale : float
        ``point_scales[worst_point_index]``.
    tol : float
        Relative tolerance of ``outside_mask`` (multiplies ``ams.size``).
    ams_size : float
        ``ams.size``, the length scale of the tolerance.
    """

    _summary_fields = ("controllable", "disturbance_scale", "required_scale")

    disturbance_scale: float
    required_scale: float
    disturbance_binding: Binding | None
    required_binding: Binding | None
    outside_mask: np.ndarray
    point_scales: np.ndarray
    worst_point_index: int
    worst_point_violation: float
    worst_point_scale: float
    tol: float
    ams_size: float

    @property
    def n_points(self) -> int:
        """Number of disturbance points tested."""
        return int(self.outside_mask.size)

    @property
    def disturbance_points_outside(self) -> int:
        """Number of disturbance points outside the AMS (beyond ``tol * ams_size``)."""
        return int(np.count_nonzero(self.outside_mask))

    @property
    def outside_indices(self) -> np.ndarray:
        """Indices of the points outside the AMS, shape (disturbance_points_outside,)."""
        return np.flatnonzero(self.outside_mask)

    @property
    def controllable(self) -> bool:
        """Whether the whole Minkowski sum D ⊕ M lies in the AMS: ``required_scale >= 1``."""
        return bool(self.required_scale >= 1.0)

    def _science(self) -> dict[str, object]:
        """JSON-ready summary: plain floats, ints and lists, SI channel units, ``None`` for infinity."""
        return {
            "controllable": self.controllable,
            "disturbance_scale": finite_or_none(self.disturbance_scale),
            "required_scale": finite_or_none(self.required_scale),
            "disturbance_binding": None if self.disturbance_binding is None else self.disturbance_binding.to_dict(),
            "required_binding": None if self.required_binding is None else self.required_binding.to_dict(),
            "n_points": self.n_points,
            "disturbance_points_outside": self.disturbance_points_outside,
            "outside_indices": [int(i) for i in self.outside_indices],
            "worst_point_index": int(self.worst_point_index),
            "worst_point_violation": float(self.worst_point_violation),
            "worst_point_scale": finite_or_none(self.worst_point_scale),
            "tol": float(self.tol),
            "ams_size": float(self.ams_size),
        }


def _point_pass(
    n: np.ndarray, b: np.ndarray, p: np.ndarray, zero_tol: float, chunk: int, sigma: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One blocked pass over ``n @ p.T``: support per facet, violation and own scale per point.

    ``p`` are the points divided by ``sigma`` (a power of two); the own scales
    are those of the unscaled points, ``(1 / sigma) / gauge`` (no overflow
    for a point that is small against ``sigma``).

    Blocks are (f, c) with the facets as rows: both the per-facet arg-max
    (along rows) and the per-point maxima (down columns) then run over
    contiguous memory.
    """
    f = n.shape[0]
    positive = b > 0
    inv_b = np.where(positive, 1.0 / np.where(positive, b, 1.0), 0.0)[:, None]
    b_col = (b / sigma)[:, None]  # the violation in the scaled units (b / sigma exact but for subnormals)
    h = np.full(f, -np.inf)
    arg = np.zeros(f, dtype=np.intp)
    violation = np.empty(p.shape[0])
    scales = np.empty(p.shape[0])
    step = max(1, chunk // max(f, 1))
    rows = np.arange(f)
    for start in range(0, p.shape[0], step):
        block = n @ p[start : start + step].T  # (f, c): n_j . p
        stop = start + block.shape[1]
        idx = np.argmax(block, axis=1)
        best = block[rows, idx]
        better = best > h
        h = np.where(better, best, h)
        arg = np.where(better, idx + start, arg)
        violation[start:stop] = np.max(block - b_col, axis=0)
        gauge = np.max(block * inv_b, axis=0)
        if not positive.all():
            leaves = np.any(block[~positive] > zero_tol, axis=0)
            gauge = np.where(leaves, np.inf, gauge)
        with np.errstate(divide="ignore", over="ignore"):
            scales[start:stop] = np.where(gauge > 0, (1.0 / sigma) / gauge, np.inf)
    return h, arg, violation, scales


def exact_containment(
    ams: AttainableMomentSet,
    points: object,
    maneuver_half_widths: object,
    *,
    tol: float = OUTSIDE_TOL,
    chunk_elements: int = CHUNK_ELEMENTS,
) -> ContainmentResult:
    """Exact containment of the disturbance hull and of its sum with the maneuver box in the AMS.

    No query directions: every facet (n_j, b_j) of the AMS is tested with the
    support functions ``h_D(n_j) = max_p n_j . p`` and
    ``h_M(n_j) = sum_i |n_ji| h_i``.

    Parameters
    ----------
    ams : AttainableMomentSet
        The attainable set; ``ams.normals @ (x - ams.origin) <= ams.offsets``
        (for a flat set the ±w equality rows with offset 0 are included, so a
        set leaving the flat AMS gets scale 0).
    points : array_like, shape (p, k)
        Disturbance points relative to ``ams.origin`` (for the RMS: deviations
        from hover, ``RMSResult.disturbance.points``), p >= 1.
    maneuver_half_widths : array_like, shape (k,)
        Half-widths of the maneuver box (eq. 29's limits), all > 0
        (Δn_z in 1, rates in rad/s²).
    tol : float, optional
        A point is outside when some facet is violated by more than
        ``tol * ams.size`` (default :data:`OUTSIDE_TOL` = 1e-12).
    chunk_elements : int, optional
        Block size of the point-by-facet products (memory bound).

    Returns
    -------
    ContainmentResult

    Raises
    ------
    InputError
        If ``ams`` is not an AttainableMomentSet, a half-width is not
        positive or ``tol`` is negative.
    ShapeError, NonFiniteError
        For malformed ``points`` or ``maneuver_half_widths``.
    """
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    k = ams.k
    p = as_points(points, k, "points")
    w = as_vector(maneuver_half_widths, "maneuver_half_widths", k)
    _check_positive(w, "maneuver_half_widths")
    tol = float(tol)
    if not (math.isfinite(tol) and tol >= 0):
        raise InputError(f"tol must be a finite number >= 0; got {tol!r}")
    chunk = as_count(chunk_elements, "chunk_elements", minimum=1)

    n, b = ams.normals, ams.offsets
    # Scaled arithmetic: the points and the box are divided by a power of two sigma >= 1 that brings
    # their largest entry below 2, so no support value, norm or tolerance overflows (division by a
    # power of two is exact for normal numbers: the scales are those of the unscaled sets).  A scale of
    # the scaled sets is sigma times that of the given ones.
    sigma = _power_of_two_above(max(float(np.max(np.abs(p))), float(np.max(w))))
    ps, ws = p / sigma, w / sigma
    extent = float(np.max(np.linalg.norm(ps, axis=1)))
    h_d, _, violation, point_scales = _point_pass(n, b, ps, SUPPORT_TOL * extent, chunk, sigma)
    h_m, corners = _support_of_box(n, ws)

    s_d, j_d = _containment_scale(b, h_d, SUPPORT_TOL * extent)
    s_r, j_r = _containment_scale(b, h_d + h_m, SUPPORT_TOL * (extent + float(np.linalg.norm(ws))))
    s_d, s_r = s_d / sigma, s_r / sigma
    with np.errstate(over="ignore"):
        violation = violation * sigma  # beyond the float range only for points beyond it: inf, still "outside"

    def binding(scale: float, j: int, with_box: bool) -> Binding | None:
        if j < 0:
            return None
        # The first point (in point order) whose support on facet j ties with the maximum.
        point = tolerant_argmax(ps @ n[j])
        support = h_d + h_m if with_box else h_d
        tied: tuple[int, ...] = ()
        if 0 < scale < math.inf:
            facing = support > 0
            with np.errstate(over="ignore"):
                ratio = np.where(facing, b / np.where(facing, support, 1.0), np.inf)
            tied = tuple(tied_with(ratio, j))
        with np.errstate(over="ignore"):  # support values beyond the float range are reported as inf
            return Binding(
                scale=scale,
                facet=j,
                normal=readonly(n[j]),
                offset=float(b[j]),
                point_index=point,
                point=readonly(p[point]),
                maneuver_corner=readonly(corners[j] * sigma) if with_box else None,
                support_disturbance=float(h_d[j] * sigma),
                support_maneuver=float(h_m[j] * sigma) if with_box else 0.0,
                tied_facets=tied,
            )

    worst = tolerant_argmax(violation)
    return ContainmentResult(
        disturbance_scale=s_d,
        required_scale=s_r,
        disturbance_binding=binding(s_d, j_d, False),
        required_binding=binding(s_r, j_r, True),
        outside_mask=readonly(violation > tol * ams.size),  # inf > finite: outside
        point_scales=readonly(point_scales),
        worst_point_index=worst,
        worst_point_violation=float(violation[worst]),
        worst_point_scale=float(point_scales[worst]),
        tol=tol,
        ams_size=float(ams.size),
    )
