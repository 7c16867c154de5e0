"""The attainable moment set triangulated on its own by qhull: step 1 of the paper's intersection solver.

Zhang, Söpper and Holzapfel (2021), section 4, triangulate the set
``{B u : u_min <= u <= u_max}`` in R^3 with MATLAB's ``convhull``;
:func:`hull_triangles` does the same with qhull (``scipy.spatial.ConvexHull``)
on the mapped box corners ``B u`` (all 2^m, or only the ones that are
vertices), drops zero-area triangles and orients every triangle outward.  It
shares no facet normals or offsets with :mod:`alloc.geometry.zonotope`.  The
rays through these triangles are traced in :mod:`alloc.geometry.triangles`,
whose conventions (triangles relative to the ray origin, counter-clockwise
seen from outside) hold here.
"""

from __future__ import annotations

import numpy as np

from .._tolerances import ORIGIN_TOL, RANK_TOL
from .._validate import as_matrix, as_vector
from ..errors import (
    AllocError,
    BoundsError,
    FlatSetError,
    InputError,
    OriginOutsideError,
    SetTooLargeError,
    ShapeError,
)
from . import zonotope as zt
from .ams import AttainableMomentSet
from .hull import box_corners

__all__ = ["DEGENERATE_TOL", "MAX_CORNER_M", "MAX_CORNER_M_FORCED", "VERTEX_SOURCES", "hull_triangles"]

#: Triangles whose height (twice the area over the longest edge) is below this
#: fraction of the scale are dropped: qhull's triangulated output can hold
#: zero-area triangles, whose normal is rounding noise.  Dropping them leaves
#: gaps of that width at most, far inside ``EDGE_TOL``.
DEGENERATE_TOL = 1e-13
#: ``vertices="auto"`` sends the 2^m box corners to qhull up to this m, and
#: builds the vertices by pruned Minkowski sums above it.
MAX_CORNER_M = 12
#: Largest m for which ``vertices="corners"`` enumerates the 2^m box corners.
MAX_CORNER_M_FORCED = 20
#: The ways :func:`hull_triangles` can find the points it sends to qhull.
VERTEX_SOURCES: tuple[str, ...] = ("auto", "corners", "minkowski", "ams")


def _hull_vertex_points(points: np.ndarray) -> np.ndarray:
    """The points qhull keeps as vertices of their convex hull (full-dimensional input)."""
    from scipy.spatial import ConvexHull, QhullError  # on use: keeps import alloc light

    try:
        hull = ConvexHull(points)
    except QhullError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "no message"
        raise AllocError(f"qhull failed on {points.shape[0]} points of the set: {first}") from None
    return points[hull.vertices]


def _minkowski_points(generators: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Vertices of ``centre + G s``, ``|s| <= 1``, by Minkowski sums pruned to their hull.

    ``Z_j = Z_{j-1} + [-g_j, g_j]`` has its vertices among ``V_{j-1} ± g_j``, so
    adding one generator at a time and keeping qhull's vertices after each step
    gives the corners that are vertices of the set without enumerating all 2^m
    of them (a 3-D zonotope has at most ``m (m - 1) + 2`` vertices).  The three
    most independent generators (QR with column pivoting) go first, so every
    pruned point set is full-dimensional.
    """
    from scipy.linalg import qr

    _, _, order = qr(generators, mode="economic", pivoting=True)
    points = centre[None, :]
    for step, j in enumerate(order):
        g = generators[:, j]
        if not np.any(g):
            continue
        points = np.concatenate([points - g, points + g])
        if step >= 2 and points.shape[0] > 8:
            points = _hull_vertex_points(points)
    return points


def _stable_normals(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals of the planes through each triangle's vertices, and each triangle's height.

    ``n = (P2 - P1) x (P3 - P1)`` carries a rounding error of about
    ``eps |e1| |e2|`` in every direction; for a needle triangle (area much
    smaller than its edges squared) the part of that error along the
    triangle's long edge tilts the plane along the needle by
    ``eps |e1| |e2| / area`` and moves its far end by that times the edge
    length.  Removing the normal's component along the longest edge leaves
    only a tilt about that edge, which moves points of the triangle (all within
    its small height of that edge) by about ``eps`` times the edge length.

    Parameters
    ----------
    tris : ndarray, shape (T, 3, 3)

    Returns
    -------
    normals : ndarray, shape (T, 3)
        Unit normals (direction of ``(P2 - P1) x (P3 - P1)``).
    heights : ndarray, shape (T,)
        Twice the area over the longest edge.
    """
    e1 = tris[:, 1] - tris[:, 0]
    e2 = tris[:, 2] - tris[:, 0]
    e3 = tris[:, 2] - tris[:, 1]
    n = np.cross(e1, e2)
    edges = np.stack([e1, e2, e3], axis=1)  # (T, 3, 3)
    lengths = np.linalg.norm(edges, axis=2)
    longest = np.argmax(lengths, axis=1)
    rows = np.arange(tris.shape[0])
    a = edges[rows, longest]
    a_len = lengths[rows, longest]
    with np.errstate(divide="ignore", invalid="ignore"):
        a = a / a_len[:, None]
        n = n - np.sum(n * a, axis=1)[:, None] * a
        norm = np.linalg.norm(n, axis=1)
        heights = np.where(a_len > 0, norm / a_len, 0.0)
        normals = n / norm[:, None]
    return normals, heights


def hull_triangles(
    B: object, u_min: object, u_max: object, origin: object = None, *, vertices: str = "auto"
) -> np.ndarray:
    """Outward-oriented triangles of the AMS boundary, by qhull, relative to ``origin``.

    The points sent to qhull are the mapped box corners ``B u`` (all 2^m of
    them, or the ones that are vertices); qhull's triangulated output
    (``ConvexHull.simplices``) gives the triangles, each parallelogram facet of
    the zonotope as (at least) two triangles.  Zero-area triangles of the
    triangulation are dropped.  No facet of
    :mod:`alloc.geometry.zonotope` is used.

    Parameters
    ----------
    B : array_like, shape (3, m)
        Effectiveness matrix of the three generalized forces (e.g. the paper's
        n_z, p_dot, r_dot sub-model), m >= 3 effectors.
    u_min, u_max : array_like, shape (m,)
        Effector limits, ``u_min <= u_max``.
    origin : array_like, shape (3,), optional
        The point rays start from, in moment coordinates (default 0).  Must
        lie in the set; the boundary is allowed.
    vertices : {"auto", "corners", "minkowski", "ams"}, keyword-only
        Which points qhull gets: ``"corners"`` all 2^m mapped box corners
        (m <= 20); ``"minkowski"`` the corners that are vertices, found by
        adding one generator at a time and pruning to the hull after each
        (exact corners, no 2^m enumeration); ``"ams"``
        :attr:`AttainableMomentSet.vertices` (closed-form zonotope vertices;
        they can be off by ~1e-9 of the set's size when two columns of B are
        parallel to ~1e-9); ``"auto"`` (default) is ``"corners"`` for
        m <= ``MAX_CORNER_M`` and ``"minkowski"`` above.

    Returns
    -------
    ndarray, shape (T, 3, 3)
        ``triangles[i] = (P1, P2, P3)`` as rows, moment units, relative to
        ``origin``, ordered so that ``(P2 - P1) x (P3 - P1)`` points out of
        the set.

    Raises
    ------
    ShapeError
        If B does not have 3 rows (the solver is 3-D), or for malformed limits
        or origin.
    NonFiniteError, BoundsError
        For non-finite inputs or ``u_min > u_max``.
    FlatSetError
        If the set is flat (the generators span fewer than 3 dimensions).
    OriginOutsideError
        If ``origin`` lies outside the set by more than ``ORIGIN_TOL`` times
        its size (the tolerance of :class:`AttainableMomentSet`).
    SetTooLargeError
        For ``vertices="corners"`` with m > 20.
    InputError
        For an unknown ``vertices``.
    """
    B = as_matrix(B, "B")
    k, m = B.shape
    if k != 3:
        raise ShapeError(
            f"B has {k} rows; expected 3: the paper's triangles solver works in R^3 (use method 'hrep' for k = {k})"
        )
    u_min = as_vector(u_min, "u_min", m)
    u_max = as_vector(u_max, "u_max", m)
    bad = np.flatnonzero(u_min > u_max)
    if bad.size:
        j = int(bad[0])
        raise BoundsError(
            f"u_min must not exceed u_max; effector {j} has u_min = {u_min[j]:.6g} > u_max = {u_max[j]:.6g}"
        )
    origin = np.zeros(3) if origin is None else as_vector(origin, "origin", 3)
    if vertices not in VERTEX_SOURCES:
        raise InputError(f"vertices must be one of {', '.join(map(repr, VERTEX_SOURCES))}; got {vertices!r}")

    generators = B * ((u_max - u_min) / 2.0)
    centre = B @ (u_min + u_max) / 2.0
    # The set's size as AttainableMomentSet measures it, for the same origin tolerance.
    size = float(max(np.sum(np.linalg.norm(generators, axis=0)), np.max(np.abs(centre)), 1e-300))
    sv = np.linalg.svd(generators, compute_uv=False)
    plain_rank = int(np.sum(sv > RANK_TOL * sv[0])) if sv.size and sv[0] > 0 else 0
    # AttainableMomentSet's rank: also read with the rows scaled, so rows in very different units
    # (e.g. 1e3 and 1e-9) are not taken for a flat set.
    rank = plain_rank if plain_rank == 3 else int(zt._reduce(generators).shape[1])
    if rank < 3:
        raise FlatSetError(
            f"the paper's triangles solver needs a full-dimensional set; this one is flat "
            f"(the generators have rank {rank} < 3): use method 'hrep'"
        )

    source = vertices
    if source == "auto":
        source = "corners" if m <= MAX_CORNER_M else "minkowski"
    if source == "corners":
        if m > MAX_CORNER_M_FORCED:
            raise SetTooLargeError(
                f"vertices='corners' enumerates the 2^m box corners; m = {m} exceeds the limit of "
                f"{MAX_CORNER_M_FORCED} effectors: use vertices='minkowski'"
            )
        points = box_corners(u_min, u_max) @ B.T
    elif source == "minkowski":
        points = _minkowski_points(generators, centre)
    else:
        points = np.asarray(AttainableMomentSet(B, u_min, u_max, origin=origin).vertices)

    rel = points - origin
    from scipy.spatial import ConvexHull, QhullError  # on use: keeps import alloc light

    # Rows in very different units: qhull sees the points with each row divided by its generators' largest
    # entry (a positive diagonal map keeps the hull's faces, so its simplices index the same triangles).
    row_scale = np.max(np.abs(generators), axis=1) if plain_rank < 3 else np.ones(3)
    try:
        hull = ConvexHull(rel / row_scale)
    except QhullError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "no message"
        raise AllocError(f"qhull failed on the {rel.shape[0]} points of the set: {first}") from None
    tris = rel[hull.simplices]  # (T, 3, 3)
    normals, heights = _stable_normals(tris)
    scale = float(np.max(np.linalg.norm(rel[hull.vertices], axis=1)))
    keep = heights > DEGENERATE_TOL * scale
    tris, normals = tris[keep], normals[keep]
    # Orient outward: the centroid of the hull's vertices is strictly inside.
    inside = rel[hull.vertices].mean(axis=0)
    flip = np.sum(normals * (tris[:, 0] - inside), axis=1) < 0.0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    normals[flip] *= -1.0
    offsets = np.sum(normals * tris[:, 0], axis=1)  # P1 . n: distance of the plane from the origin
    worst = int(np.argmin(offsets))
    if offsets[worst] < -ORIGIN_TOL * size:
        raise OriginOutsideError(
            f"origin lies outside the set by {-offsets[worst]:.6g} beyond the triangle with normal "
            f"{np.array2string(normals[worst], precision=4)}; expected a point B u with u_min <= u <= u_max"
        )
    return np.ascontiguousarray(tris)

