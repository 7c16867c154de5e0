"""Exact containment of required sets in the attainable moment set, and the searched worst direction of eq. 32.

The RMS paper (Söpper et al. 2021, eq. 29-32) checks controllability along a
finite grid of query directions: ``a_AMS(d) >= a_RMS,D(d) + a_RMS,M(d)``.  A
grid can miss a thin failing band between its directions.  This module
answers the same questions without directions, or with a searched direction:

* **Exact containment** (no directions).  A convex set S lies in the AMS
  ``{x : N (x - origin) <= b}`` exactly when ``h_S(n_j) <= b_j`` for every
  facet j, with h_S the support function.  The largest s >= 0 with
  ``s S`` inside is ``min_j b_j / h_S(n_j)`` over the facets with
  ``h_S(n_j) > 0``; the facet and the point (and box corner) that attain it
  are the certificate.  Support functions: ``h_D(n) = max_p n . p`` for the
  hull of the disturbance points, ``h_M(n) = sum_i |n_i| h_i`` for the
  maneuver box of half-widths h, ``h_{D ⊕ M} = h_D + h_M``.
* **Searched worst direction**: the minimum over all directions of the
  margin ``m(d) = (a_AMS - a_RMS) / a_AMS`` of eq. 32, by a dense start and
  local refinement.

How the two relate (D, M and the AMS convex and containing the origin; all
three are star-shaped with radial functions a_D, a_M, a_AMS):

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
(one row per facet), and every point or direction here is relative to the
AMS's ``origin`` (for the RMS: deviations from hover, Δn_z = n_z - 1 in 1,
angular accelerations in rad/s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._ties import SEARCH_TIE_RTOL, tied_with, tolerant_argmax, tolerant_argmin, tolerant_smallest
from .._validate import as_directions, as_matrix, as_points, as_vector
from ..errors import InputError, OriginOutsideError, ShapeError
from ..geometry import zonotope as zt
from ..geometry.ams import AttainableMomentSet
from ..geometry.directions import uniform_directions
from ..geometry.hull import PointHull
from ..rays import boundary_scale

__all__ = [
    "OUTSIDE_TOL",
    "SUPPORT_TOL",
    "CHUNK_ELEMENTS",
    "support_of_points",
    "support_of_box",
    "containment_scale",
    "Binding",
    "ContainmentResult",
    "exact_containment",
    "margin_parts",
    "WorstDirection",
    "worst_margin_direction",
]

#: A point counts as outside when it violates some facet by more than this fraction of ``ams.size``.
OUTSIDE_TOL = 1e-12
#: A support value at most this fraction of the set's extent counts as 0 (the set lies in the facet's
#: plane to rounding), so a zero-offset facet does not bind on rounding noise.  Same value as the
#: facing tolerance of :func:`alloc.geometry.zonotope.ray_scale_hrep`.
SUPPORT_TOL = 1e-13
#: Elements of one point-by-facet block in the support computations (bounds memory for large p·f).
CHUNK_ELEMENTS = 65_536
#: Facing tolerance of zero-offset facets in the margin evaluation, relative to ``|d|``
#: (as in :func:`alloc.geometry.zonotope.ray_scale_hrep`).
_FACING_TOL = 1e-13


# --------------------------------------------------------------------------- validation helpers
def _check_normals_points(normals: object, points: object, points_name: str) -> tuple[np.ndarray, np.ndarray]:
    n = as_matrix(normals, "normals")
    p = as_points(points, n.shape[1], points_name)
    return n, p


def _check_chunk(chunk_elements: object) -> int:
    if isinstance(chunk_elements, bool) or not isinstance(chunk_elements, (int, np.integer)) or chunk_elements < 1:
        raise InputError(f"chunk_elements must be a positive integer; got {chunk_elements!r}")
    return int(chunk_elements)


def _check_positive(values: np.ndarray, name: str) -> None:
    bad = np.flatnonzero(~(values > 0))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{name} must be positive; {name}[{i}] is {float(values[i])!r}; expected every entry > 0")


def _check_count(value: object, name: str, *, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}; got {value!r}")
    return int(value)


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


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
    return _support_of_points(n, p, _check_chunk(chunk_elements))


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
    ratio = np.where(facing, b / np.where(facing, h, 1.0), np.inf)
    j = tolerant_argmin(ratio)  # mirror facets tie: the first in facet order, not the one rounding favours
    return float(ratio[j]), j


# --------------------------------------------------------------------------- results
def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class Binding:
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

    def to_dict(self) -> dict[str, object]:
        """JSON-ready record: plain floats and lists, SI channel units, ``None`` for infinity."""
        return {
            "scale": _finite_or_none(self.scale),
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


@dataclass(frozen=True)
class ContainmentResult:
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

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary: plain floats, ints and lists, SI channel units, ``None`` for infinity."""
        return {
            "controllable": self.controllable,
            "disturbance_scale": _finite_or_none(self.disturbance_scale),
            "required_scale": _finite_or_none(self.required_scale),
            "disturbance_binding": None if self.disturbance_binding is None else self.disturbance_binding.to_dict(),
            "required_binding": None if self.required_binding is None else self.required_binding.to_dict(),
            "n_points": self.n_points,
            "disturbance_points_outside": self.disturbance_points_outside,
            "outside_indices": [int(i) for i in self.outside_indices],
            "worst_point_index": int(self.worst_point_index),
            "worst_point_violation": float(self.worst_point_violation),
            "worst_point_scale": _finite_or_none(self.worst_point_scale),
            "tol": float(self.tol),
            "ams_size": float(self.ams_size),
        }


def _point_pass(
    n: np.ndarray, b: np.ndarray, p: np.ndarray, zero_tol: float, chunk: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One blocked pass over ``n @ p.T``: support per facet, violation and own scale per point.

    Blocks are (f, c) with the facets as rows: both the per-facet arg-max
    (along rows) and the per-point maxima (down columns) then run over
    contiguous memory.
    """
    f = n.shape[0]
    positive = b > 0
    inv_b = np.where(positive, 1.0 / np.where(positive, b, 1.0), 0.0)[:, None]
    b_col = b[:, None]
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
        with np.errstate(divide="ignore"):
            scales[start:stop] = np.where(gauge > 0, 1.0 / gauge, np.inf)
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
    chunk = _check_chunk(chunk_elements)

    n, b = ams.normals, ams.offsets
    extent = float(np.max(np.linalg.norm(p, axis=1)))
    h_d, _, violation, point_scales = _point_pass(n, b, p, SUPPORT_TOL * extent, chunk)
    h_m, corners = _support_of_box(n, w)

    s_d, j_d = _containment_scale(b, h_d, SUPPORT_TOL * extent)
    s_r, j_r = _containment_scale(b, h_d + h_m, SUPPORT_TOL * (extent + float(np.linalg.norm(w))))

    def binding(scale: float, j: int, with_box: bool) -> Binding | None:
        if j < 0:
            return None
        # The first point (in point order) whose support on facet j ties with the maximum.
        point = tolerant_argmax(p @ n[j])
        support = h_d + h_m if with_box else h_d
        tied: tuple[int, ...] = ()
        if 0 < scale < math.inf:
            facing = support > 0
            ratio = np.where(facing, b / np.where(facing, support, 1.0), np.inf)
            tied = tuple(tied_with(ratio, j))
        return Binding(
            scale=scale,
            facet=j,
            normal=_readonly(n[j]),
            offset=float(b[j]),
            point_index=point,
            point=_readonly(p[point]),
            maneuver_corner=_readonly(corners[j]) if with_box else None,
            support_disturbance=float(h_d[j]),
            support_maneuver=float(h_m[j]) if with_box else 0.0,
            tied_facets=tied,
        )

    worst = tolerant_argmax(violation)
    return ContainmentResult(
        disturbance_scale=s_d,
        required_scale=s_r,
        disturbance_binding=binding(s_d, j_d, False),
        required_binding=binding(s_r, j_r, True),
        outside_mask=_readonly(violation > tol * ams.size),
        point_scales=_readonly(point_scales),
        worst_point_index=worst,
        worst_point_violation=float(violation[worst]),
        worst_point_scale=float(point_scales[worst]),
        tol=tol,
        ams_size=float(ams.size),
    )


# --------------------------------------------------------------------------- margins along directions
class _Gauge:
    """``g(d) = max_j n_j . d / b_j`` of ``normals @ x <= offsets`` (ray scale ``1 / g``), precomputed.

    Zero-offset rows give ``g = inf`` where ``n . d > _FACING_TOL |d|`` (the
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
            leaves = np.any(zt.thin_matmul(d, self.zero) > _FACING_TOL * np.linalg.norm(d, axis=1)[:, None], axis=1)
            g = np.where(leaves, np.inf, g)
        return g

    def one(self, d: np.ndarray) -> float:
        """Gauge of one direction (k,)."""
        g = float(np.max(d @ self.scaled)) if self.has_positive else 0.0
        if self.zero.shape[1] and float(np.max(d @ self.zero)) > _FACING_TOL * float(np.linalg.norm(d)):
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
@dataclass(frozen=True)
class WorstDirection:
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
            "margin": _finite_or_none(self.margin),
            "a_disturbance": _finite_or_none(self.a_disturbance),
            "a_maneuver": float(self.a_maneuver),
            "a_required": _finite_or_none(self.a_required),
            "a_attainable": float(self.a_attainable),
            "n_evaluations": int(self.n_evaluations),
            "start_margin": _finite_or_none(self.start_margin),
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
        minimize,  # on use: keeps ``import alloc.controllability.containment`` light
    )

    w, s = _check_search_inputs(ams, hull, maneuver_half_widths, scales)
    k = ams.k
    n_start = _check_count(n_start, "n_start", minimum=1)
    n_refine = _check_count(n_refine, "n_refine", minimum=0)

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
        direction=_readonly(direction),
        margin=float(margin),
        a_disturbance=a_d,
        a_maneuver=a_m,
        a_attainable=a_a,
        n_evaluations=int(n_eval),
        start_margin=start_margin,
        n_starts=int(x.shape[0]),
        tied_directions=_readonly(twins),
    )
