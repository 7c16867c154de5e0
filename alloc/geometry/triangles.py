"""The intersection solver of Zhang, Söpper and Holzapfel (2021), section 4, built from its own hull.

This module follows the paper's pipeline as written and shares no facet
normals or offsets with :mod:`alloc.geometry.zonotope`:

1. the attainable moment set (AMS) ``{B u : u_min <= u <= u_max}`` in R^3 is
   triangulated on its own, by qhull (``scipy.spatial.ConvexHull``, the
   counterpart of MATLAB's ``convhull`` the paper uses) on the mapped box
   corners ``B u``; every triangle is oriented outward
   (:func:`~alloc.geometry.triangulation.hull_triangles`);
2. for each query direction q (unit), a Rodrigues rotation R with
   ``R q = e_x`` (equation 6) is applied to the triangles (:func:`rodrigues_to_x`);
3. only triangles on the positive-x side, i.e. facing the ray (rotated normal
   with a positive x component), are considered, and the one whose rotated
   vertices enclose the origin in the y-z plane is found by the barycentric
   origin-in-triangle test of equation 7;
4. ray tracing through that triangle's own vertices gives
   ``t = P1 . n / (m . n)`` with ``m = e_x`` and n the normal of the plane
   through P1, P2, P3 (equations 8-10), and ``λ = t / |r|`` (equation 11).

Conventions
-----------
Triangles are given relative to the ray origin (the reference point, e.g. the
hover equilibrium): a ray is ``origin + λ d``.  Vertices ``P1, P2, P3`` of a
triangle are ordered counter-clockwise seen from outside, so
``(P2 - P1) x (P3 - P1)`` is its outward normal.

Selecting the triangle
----------------------
Equation 7 gives the barycentric coordinates of the origin in the rotated
y-z plane, ``u`` (weight of P2) and ``v`` (weight of P3), and the origin is
enclosed when ``u >= 0, v >= 0, u + v <= 1``.  Their numerators are signed
doubled areas and their common denominator is the doubled area of the
projected triangle, which is positive exactly for a facing triangle.  Each
numerator divided by the length of the matching projected edge is the signed
distance ("clearance") of the origin from that edge's line, so the test
``u >= 0, v >= 0, 1 - u - v >= 0`` is ``min(clearances) >= 0``.  The edge
tolerance is stated on that distance: a triangle passes when its smallest
clearance is at least ``-EDGE_TOL * scale`` (scale: the largest vertex
distance from the origin).  Stating it as a distance, not as slack on u and
v, treats every triangle alike whatever its shape: a needle triangle (the
sliver facet of two nearly parallel columns of B) has a tiny denominator, so
slack on u and v would accept or reject it almost at random.

A ray through an edge or a vertex shared by several triangles passes the
test for all of them.  For a convex set with the origin inside, the ray
leaves the set at exactly one point, every facing triangle whose projection
encloses the origin contains that exit point (its plane is crossed at the
exit's t > 0), and triangles on the far side of the origin face away.  So
any passing triangle gives the same t up to rounding.  The selection runs in
two stages:

1. equation 7 without tolerance: where exactly one facing triangle encloses
   the origin (all three numerators >= 0) and the ray meets it squarely
   (``m . n >= SQUARE_TOL``), that triangle is the exit (nearly every ray);
2. every other ray (through a shared edge or vertex, through a needle
   triangle whose signs rounding can flip, or meeting its triangle at a
   grazing angle) takes the facing triangle with the **largest** clearance,
   the one that encloses the origin most deeply, clearances equal to within
   ``TIE_TOL * scale`` going to the triangle met most squarely (its plane is
   the least sensitive to where on the edge the ray passes).  It is accepted
   when its clearance is at least ``-EDGE_TOL * scale``; otherwise λ is NaN.

This choice does not depend on the order of the triangles, and in a
triangulation that is convex only up to rounding (qhull merges nearly
coplanar facets) it is the triangle the ray really crosses: the plane of a
neighbour that misses the ray by a small distance is not used.  Taking the
minimum t over all facing planes instead would be the H-representation
formula, which makes the origin-in-triangle test pointless.

Origin on the boundary
----------------------
A triangle whose plane passes within ``ZERO_OFFSET_TOL * scale`` of the
origin gets ``P1 . n = 0`` exactly: a ray that leaves the set through it has
``λ = 0``, a ray into the set does not face it, and a ray along it (``m . n``
below ``FACING_TOL``) is not stopped by it.  An origin farther than
``ORIGIN_TOL`` times the set's size outside raises
:class:`~alloc.errors.OriginOutsideError`, with the tolerance of
:class:`~alloc.geometry.ams.AttainableMomentSet`.

References
----------
Zhang, J.; Söpper, M.; Holzapfel, F. Attainable Moment Set Optimization to
Support Configuration Design: A Required Moment Set Based Approach.
Appl. Sci. 2021, 11, 3685, https://doi.org/10.3390/app11083685, section 4
(equations 6-11).
"""

from __future__ import annotations

import numpy as np

from .._tolerances import FACING_TOL, ORIGIN_TOL, ZERO_OFFSET_TOL
from .._validate import as_directions
from ..errors import (
    FlatSetError,
    InputError,
    NonFiniteError,
    OriginOutsideError,
    ShapeError,
)
from .ams import AttainableMomentSet
from .triangulation import DEGENERATE_TOL, MAX_CORNER_M, VERTEX_SOURCES, _stable_normals, hull_triangles

__all__ = [
    "DEGENERATE_TOL",
    "EDGE_TOL",
    "FACING_TOL",
    "MAX_CORNER_M",
    "SQUARE_TOL",
    "TIE_TOL",
    "VERTEX_SOURCES",
    "ZERO_OFFSET_TOL",
    "PaperTrace",
    "hull_triangles",
    "paper_triangles_scale",
    "ray_scale_paper_triangles",
    "rodrigues_to_x",
    "trace_paper_triangles",
]

#: Edge tolerance of the origin-in-triangle test, as a distance in units of the
#: triangles' scale (largest vertex distance from the origin): a triangle passes
#: when the origin is at most this far outside each of its projected edges.  Only
#: a triangulation with a hole would need it; rounding is about 1e-16.
EDGE_TOL = 1e-9
#: First stage of the selection: a single triangle passing equation 7 without
#: tolerance is taken only if the ray meets it at least this squarely (x component
#: of its rotated unit normal); a nearly grazed triangle goes to the tie-break.
SQUARE_TOL = 1e-3
#: Tie-break of the second stage: clearances within about this fraction of the
#: scale count as equal, and the triangle the ray meets most squarely wins.
TIE_TOL = 1e-12
#: Directions x triangles elements per block of the vectorised solver.
CHUNK_ELEMENTS = 65_536


# ----------------------------------------------------------- the rotation
def rodrigues_to_x(q: np.ndarray) -> np.ndarray:
    """Rotation matrices R with ``R q = e_x`` (equation 6), by Rodrigues' formula.

    With axis ``v = q x e_x = (0, q_z, -q_y)`` and ``c = q . e_x``,
    ``R = I + [v]x + [v]x^2 / (1 + c) = c I + [v]x + v v^T / (1 + c)``.  The
    formula divides by ``1 + c``, which vanishes at ``q = -e_x`` (the rotation
    axis is then undefined).  For ``c < 0`` the rotation ``R'`` of ``-q`` is
    used instead (``1 + c' = 1 - c >= 1``), followed by the half turn
    ``S = diag(-1, -1, 1)`` about z: ``R = S R'``, so ``R q = S (-e_x) = e_x``
    and R stays a proper rotation.

    Parameters
    ----------
    q : ndarray, shape (n, 3)
        Unit vectors.

    Returns
    -------
    ndarray, shape (n, 3, 3)
        Proper rotations (orthogonal, determinant +1); the first row of each
        is q.
    """
    q = np.asarray(q, dtype=float)
    back = q[:, 0] < 0.0
    p = np.where(back[:, None], -q, q)
    c, y, z = p[:, 0], p[:, 1], p[:, 2]
    w = 1.0 / (1.0 + c)
    R = np.empty((q.shape[0], 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = c, y, z
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = -y, c + z * z * w, -y * z * w
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -z, -y * z * w, c + y * y * w
    R[back, :2, :] *= -1.0  # S R': negate the first two rows
    return R


# ------------------------------------------------------------ the solver
def _check_triangles(triangles: object) -> np.ndarray:
    try:
        tris = np.asarray(triangles, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"triangles must be an array of numbers; numpy cannot read it as float ({exc})") from None
    if tris.ndim != 3 or tris.shape[1] != 3:
        raise ShapeError(f"triangles must have shape (T, 3, 3) (three vertices per row); got shape {tris.shape}")
    if tris.shape[2] != 3:
        raise ShapeError(
            f"triangles must have shape (T, 3, 3); got vertices in R^{tris.shape[2]}: "
            "the paper's triangles solver works in R^3 only (expected 3 coordinates)"
        )
    if tris.shape[0] < 4:
        raise ShapeError(f"triangles holds {tris.shape[0]} triangles; a closed surface in R^3 needs at least 4")
    if not np.all(np.isfinite(tris)):
        bad = np.argwhere(~np.isfinite(tris))[0]
        raise NonFiniteError(
            f"triangles must be finite; found {tris[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
        )
    return tris


def _eq7_numerators(
    y1: np.ndarray,
    z1: np.ndarray,
    y2: np.ndarray,
    z2: np.ndarray,
    ya: np.ndarray,
    za: np.ndarray,
    yb: np.ndarray,
    zb: np.ndarray,
    yc: np.ndarray,
    zc: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numerators of equation 7's barycentric coordinates of the origin, in the rotated y-z plane.

    With ``P1 = (y1, z1)``, ``P2 = (y2, z2)`` and the rotated edges ``P2 - P1 = (ya, za)``,
    ``P3 - P1 = (yb, zb)``, ``P3 - P2 = (yc, zc)``, equation 7 reads

    ``u = [y1 (z1 - z3) + z1 (y3 - y1)] / den = (z1 yb - y1 zb) / den``,
    ``v = [z1 (y1 - y2) + y1 (z2 - z1)] / den = (y1 za - z1 ya) / den``,
    ``den = (y2 - y1)(z3 - z1) - (y3 - y1)(z2 - z1) = ya zb - yb za``,

    and ``1 - u - v = (y2 zc - z2 yc) / den``.  For a facing triangle
    (``den > 0``) the origin is enclosed when all three numerators are >= 0;
    each numerator over the length of its projected edge (P1P3, P1P2, P2P3)
    is the signed distance of the origin from that edge's line.  Each is
    formed from one vertex and one edge, never as a difference of two large
    products of vertices, so short edges keep their accuracy.

    Parameters
    ----------
    y1, z1, y2, z2, ya, za, yb, zb, yc, zc : ndarray, shape (c, T)
        Rotated coordinates, c directions by T triangles.

    Returns
    -------
    nu, nv, nw : ndarray, shape (c, T)
        ``u den``, ``v den`` and ``(1 - u - v) den``.
    """
    nu = z1 * yb
    nu -= y1 * zb
    nv = y1 * za
    nv -= z1 * ya
    nw = y2 * zc
    nw -= z2 * yc
    return nu, nv, nw


class PaperTrace:
    """What the solver found for each direction: λ, the triangle it exits through, and its test values.

    Attributes
    ----------
    scale : ndarray, shape (n,)
        λ (equation 11), in units of each direction's length; NaN where no
        facing triangle passed the origin-in-triangle test.
    triangle : ndarray of intp, shape (n,)
        Index (into the triangles) of the selected triangle; -1 where none.
    t : ndarray, shape (n,)
        Distance from the origin to the exit point along the unit ray
        (equation 10), moment units.
    u, v : ndarray, shape (n,)
        Equation 7's barycentric coordinates of the origin in the selected
        triangle (rotated y-z plane): weights of P2 and P3.
    clearance : ndarray, shape (n,)
        Smallest signed distance of the origin from the selected triangle's
        projected edges, moment units (>= ``-EDGE_TOL * scale`` when accepted).
    exact_pass : ndarray of bool, shape (n,)
        True where exactly one facing triangle passed equation 7 without
        tolerance (the first stage); False where the tie-break of the second
        stage chose (rays through edges and vertices, needle triangles).
    """

    __slots__ = ("clearance", "exact_pass", "scale", "t", "triangle", "u", "v")

    def __init__(self, n: int) -> None:
        self.scale = np.full(n, np.nan)
        self.triangle = np.full(n, -1, dtype=np.intp)
        self.t = np.full(n, np.nan)
        self.u = np.full(n, np.nan)
        self.v = np.full(n, np.nan)
        self.clearance = np.full(n, np.nan)
        self.exact_pass = np.zeros(n, dtype=bool)

    def __repr__(self) -> str:
        return f"PaperTrace(n={self.scale.size}, failed={int(np.sum(self.triangle < 0))})"


def _edge_lengths(
    ya: np.ndarray, za: np.ndarray, yb: np.ndarray, zb: np.ndarray, yc: np.ndarray, zc: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lengths of the projected edges P1P3, P1P2 and P2P3 (the denominators of the clearances), any shape."""
    return np.sqrt(yb * yb + zb * zb), np.sqrt(ya * ya + za * za), np.sqrt(yc * yc + zc * zc)


def trace_paper_triangles(triangles: object, directions: object) -> PaperTrace:
    """λ along each direction by the paper's rotated-triangle method, with the triangle selected.

    For each block of directions: rotate (equation 6), compute equation 7's
    numerators for every triangle, keep the triangles facing the ray
    (``m . n > FACING_TOL``).  First stage: where exactly one facing triangle
    encloses the origin (all numerators >= 0, no tolerance) and the ray meets
    it at ``m . n >= SQUARE_TOL``, it is the exit triangle.  Second stage, for
    the other rows (a ray through a shared edge or vertex passes for several
    triangles; rounding can fail all of them): the facing triangle with the
    largest clearance (smallest signed distance of the origin from its
    projected edges) plus ``TIE_TOL * scale * (m . n)`` is taken, so that
    clearances equal to within rounding go to the triangle the ray meets most
    squarely (its plane is the least sensitive to where on the edge the ray
    passes); it is accepted when its clearance is >= ``-EDGE_TOL * scale``.
    Then ``t = P1 . n / (m . n)`` (equation 10) and ``λ = t / |r|``
    (equation 11).

    Parameters
    ----------
    triangles : array_like, shape (T, 3, 3)
        Outward-oriented boundary triangles relative to the ray origin (from
        :func:`hull_triangles`): ``(P2 - P1) x (P3 - P1)`` points out.
    directions : array_like, shape (n, 3) or (3,)
        Query directions r, any non-zero length.

    Returns
    -------
    PaperTrace

    Raises
    ------
    ShapeError
        If triangles is not (T, 3, 3) or directions not (n, 3) (k must be 3).
    NonFiniteError, DirectionError
        For non-finite input or a zero direction.
    InputError
        If a triangle has zero area.
    OriginOutsideError
        If the origin lies outside the triangulated surface (a plane offset
        below ``-ORIGIN_TOL`` times the scale).
    """
    tris = _check_triangles(triangles)
    d = as_directions(directions, 3)
    n = d.shape[0]
    T = tris.shape[0]
    normals, _ = _stable_normals(tris)
    if not np.all(np.isfinite(normals)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(normals), axis=1))[0])
        raise InputError(f"triangles[{bad}] has zero area (its normal is undefined); expected non-degenerate triangles")
    scale = float(np.max(np.linalg.norm(tris, axis=2)))
    offsets = np.sum(normals * tris[:, 0], axis=1)  # P1 . n, rotation invariant (equation 10's numerator)
    worst = int(np.argmin(offsets))
    if offsets[worst] < -ORIGIN_TOL * scale:
        raise OriginOutsideError(
            f"origin lies outside the triangulated set by {-offsets[worst]:.6g} beyond triangle {worst}; "
            "expected triangles relative to a point inside the set"
        )
    offsets = np.where(offsets <= ZERO_OFFSET_TOL * scale, 0.0, offsets)

    # The rotation is linear: the rotated edges are the rotations of the edges,
    # which are taken in the original coordinates (exact differences of the
    # vertices), so short edges keep their accuracy.
    # P1, P2 and the edges P2 - P1, P3 - P1, P3 - P2 as a stack (5, 3, T): one
    # batched product rotates them all, and every (c, T) block of its result is
    # contiguous (the elementwise arithmetic below runs about twice as fast on
    # contiguous blocks as on column slices, and one batched call costs far
    # less than ten small BLAS calls).
    stack = np.ascontiguousarray(
        np.stack(
            [tris[:, 0], tris[:, 1], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0], tris[:, 2] - tris[:, 1]]
        ).transpose(0, 2, 1)
    )
    nt = np.ascontiguousarray(normals.T)

    # |d| without overflow or underflow (|d| = 1e300 or 1e-200): each row scaled by a power of two (exact) first.
    _, exponent = np.frexp(np.max(np.abs(d), axis=1))
    scaled_lengths = np.linalg.norm(np.ldexp(d, -exponent[:, None]), axis=1)
    q = np.ldexp(d, -exponent[:, None]) / scaled_lengths[:, None]
    out = PaperTrace(n)
    step = max(1, CHUNK_ELEMENTS // T)
    for start in range(0, n, step):
        stop = min(n, start + step)
        R = rodrigues_to_x(q[start:stop])  # (c, 3, 3), equation 6
        c = stop - start
        rotated = np.concatenate([R[:, 1, :], R[:, 2, :]]) @ stack  # (5, 2c, T): rows y then z
        y1, y2, ya, yb, yc = rotated[:, :c]  # rotated y coordinates, (c, T) each
        z1, z2, za, zb, zc = rotated[:, c:]  # rotated z coordinates
        mn = R[:, 0, :] @ nt  # m . n with m = e_x: x component of the rotated unit normals
        nu, nv, nw = _eq7_numerators(y1, z1, y2, z2, ya, za, yb, zb, yc, zc)
        facing = mn > FACING_TOL  # the positive-x side
        # Stage 1: equation 7 without tolerance.
        least = np.minimum(nu, nv)
        np.minimum(least, nw, out=least)
        inside = least >= 0.0
        inside &= facing
        count = np.count_nonzero(inside, axis=1)
        pick = np.argmax(inside, axis=1)
        rows = np.arange(c)
        clean = (count == 1) & (mn[rows, pick] >= SQUARE_TOL)
        clearance = np.full(c, np.nan)
        accepted = clean.copy()
        hard = np.flatnonzero(~clean)
        if hard.size:
            # Stage 2: the deepest facing triangle, by distance, ties to the squarest.
            lb, la, lc = _edge_lengths(ya[hard], za[hard], yb[hard], zb[hard], yc[hard], zc[hard])
            with np.errstate(divide="ignore", invalid="ignore"):
                clr = np.minimum(np.minimum(nu[hard] / lb, nv[hard] / la), nw[hard] / lc)
            clr = np.where(facing[hard] & ~np.isnan(clr), clr, -np.inf)
            best = np.argmax(clr + (TIE_TOL * scale) * mn[hard], axis=1)
            pick[hard] = best
            best_clr = clr[np.arange(hard.size), best]
            clearance[hard] = best_clr
            accepted[hard] = best_clr >= -EDGE_TOL * scale
        sel_mn = mn[rows, pick]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = offsets[pick] / sel_mn  # equation 10: t = P1 . n / (m . n)
            den = ya[rows, pick] * zb[rows, pick] - yb[rows, pick] * za[rows, pick]
            u = nu[rows, pick] / den
            v = nv[rows, pick] / den
            if clean.any():
                c_rows = np.flatnonzero(clean)
                c_pick = pick[c_rows]
                lb, la, lc = _edge_lengths(
                    ya[c_rows, c_pick],
                    za[c_rows, c_pick],
                    yb[c_rows, c_pick],
                    zb[c_rows, c_pick],
                    yc[c_rows, c_pick],
                    zc[c_rows, c_pick],
                )
                clearance[c_rows] = np.minimum(
                    np.minimum(nu[c_rows, c_pick] / lb, nv[c_rows, c_pick] / la), nw[c_rows, c_pick] / lc
                )
        sl = slice(start, stop)
        out.triangle[sl] = np.where(accepted, pick, -1)
        out.t[sl] = np.where(accepted, t, np.nan)
        with np.errstate(over="ignore"):
            lam = np.ldexp(t / scaled_lengths[sl], -exponent[sl])  # equation 11, λ = t / |r|
        out.scale[sl] = np.where(accepted, lam, np.nan)
        out.u[sl] = np.where(accepted, u, np.nan)
        out.v[sl] = np.where(accepted, v, np.nan)
        out.clearance[sl] = np.where(accepted, clearance, np.nan)
        out.exact_pass[sl] = clean
    return out


def ray_scale_paper_triangles(triangles: object, directions: object) -> np.ndarray:
    """Largest λ >= 0 with ``origin + λ d`` in the set, by the paper's rotated-triangle method.

    Parameters
    ----------
    triangles : array_like, shape (T, 3, 3)
        Outward-oriented boundary triangles relative to the ray origin, from
        :func:`hull_triangles`.
    directions : array_like, shape (n, 3) or (3,)
        Query directions r, one per row; need not be unit length.

    Returns
    -------
    ndarray, shape (n,)
        ``λ = t / |r|`` (so ``λ(c r) = λ(r) / c``); 0 where the ray leaves
        from a boundary origin; NaN where no facing triangle encloses the
        origin within ``EDGE_TOL`` (never for a closed triangulated surface).

    See Also
    --------
    trace_paper_triangles : the same, with the triangle selected per direction.
    """
    return trace_paper_triangles(triangles, directions).scale


def paper_triangles_scale(ams: AttainableMomentSet, directions: object) -> np.ndarray:
    """λ for an :class:`AttainableMomentSet` by the paper's solver, the triangles cached on the set.

    The triangulation is built on the first call, from the set's ``B``,
    limits and origin by :func:`hull_triangles` (qhull on the mapped box
    corners, not the set's facets), and kept with
    ``ams.derived("paper_triangles", ...)``.

    Parameters
    ----------
    ams : AttainableMomentSet
        A full-dimensional set in R^3.
    directions : array_like, shape (n, 3) or (3,)
        Query directions; need not be unit length.

    Returns
    -------
    ndarray, shape (n,)
        λ, in units of each direction's length.

    Raises
    ------
    InputError
        If ``ams`` is not an AttainableMomentSet or its k is not 3.
    FlatSetError
        If the set is flat.
    """
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    if ams.k != 3:
        raise InputError(f"the paper's triangles solver is 3-D; the set has k = {ams.k}, expected 3: use 'hrep'")
    if ams.is_flat:
        raise FlatSetError(
            f"the paper's triangles solver needs a full-dimensional set; this one is flat (rank {ams.rank} < 3): "
            "use 'hrep'"
        )
    tris = ams.derived("paper_triangles", lambda: hull_triangles(ams.B, ams.u_min, ams.u_max, ams.origin))
    return ray_scale_paper_triangles(tris, directions)
