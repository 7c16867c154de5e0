"""The rotated-triangle intersection solver of Zhang, Söpper and Holzapfel (2021), section 4.

For each query direction q:

1. a Rodrigues rotation R with ``R q = e_x`` (equation 6) is applied to the
   AMS facets, each facet given as triangles (a parallelogram facet as two);
2. only triangles on the positive-x side, i.e. facing the ray, are kept;
3. the origin-in-triangle test in the rotated y-z plane uses the barycentric
   coordinates of equation 7 (``u >= 0, v >= 0, u + v <= 1``);
4. ray tracing gives ``t = P1 . n / (m . n)`` with ``m = e_x`` (equations 8-10),
   and ``λ = t / |r|`` (equation 11).

Vectorised over directions with numpy, in chunks.
"""

from __future__ import annotations

import numpy as np

from . import zonotope as zt

__all__ = ["facet_triangles", "rodrigues_to_x", "ray_scale_triangles"]

#: Barycentric slack so that rays through shared edges and vertices, and through
#: nearly edge-on triangles, find their triangle.  Slack is safe: every facing
#: facet plane is crossed at t >= t_exit (convexity), so an extra candidate never
#: lowers the minimum; it only guarantees the true triangle is among them.
EDGE_TOL = 1e-6
#: A triangle faces the (unit) ray when its rotated normal has x above this; as in
#: the H-representation solver, a facet through the origin that the ray only grazes
#: (n . q of rounding size) does not stop it.
FACING_TOL = 1e-13
#: Direction-by-triangle elements per block (small enough to stay in cache).
CHUNK_ELEMENTS = 131_072


def facet_triangles(G: np.ndarray, c: np.ndarray, facets: zt.ZonotopeFacets) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate the facets of a 3-D zonotope.

    A facet spanned by two generators is a parallelogram (two triangles); a
    facet spanned by more (coplanar generators) is a zonogon, fan-triangulated
    from its vertices in angular order.

    Parameters
    ----------
    G : ndarray, shape (3, m)
        Generators spanning R^3.
    c : ndarray, shape (3,)
        Centre, relative to the ray origin.
    facets : ZonotopeFacets
        Facets of the same zonotope.

    Returns
    -------
    triangles : ndarray, shape (T, 3, 3)
        Triangle vertices ``P1, P2, P3`` (rows), relative to the ray origin.
    normals : ndarray, shape (T, 3)
        Outward unit normal of each triangle's facet.
    offsets : ndarray, shape (T,)
        ``P1 . n`` of each triangle: its facet's offset.
    """
    tris = []
    tri_normals = []
    tri_offsets = []
    for normal, offset, signs in zip(facets.normals, facets.offsets, facets.signs):
        anchor = c + G @ signs.astype(float)
        free = np.flatnonzero(signs == 0)
        basis = zt._facet_basis(normal)  # (3, 2)
        if free.size == 2:
            a, b = G[:, free[0]], G[:, free[1]]
            corners = np.array([anchor - a - b, anchor + a - b, anchor + a + b, anchor - a + b])
        else:
            local = zt.zonotope_vertices(basis.T @ G[:, free], np.zeros(2))
            angle = np.arctan2(local[:, 1], local[:, 0])
            corners = anchor + local[np.argsort(angle)] @ basis.T
        for i in range(1, corners.shape[0] - 1):
            tris.append(np.stack([corners[0], corners[i], corners[i + 1]]))
            tri_normals.append(normal)
            tri_offsets.append(offset)
    return np.array(tris), np.array(tri_normals), np.array(tri_offsets)


def rodrigues_to_x(q: np.ndarray) -> np.ndarray:
    """Rotation matrices R with ``R q = e_x`` for unit vectors q, by Rodrigues' formula.

    With ``v = q x e_x`` and ``c = q . e_x``, ``R = I + [v]x + [v]x^2 / (1 + c)``.
    Directions with ``c < 0`` are first turned by π about z (which maps them to
    ``c > 0``), so the formula never divides by a number near zero.

    Parameters
    ----------
    q : ndarray, shape (n, 3)
        Unit vectors.

    Returns
    -------
    ndarray, shape (n, 3, 3)
    """
    flip = q[:, 0] < 0.0
    qq = q.copy()
    qq[flip, :2] *= -1.0  # R_z(π) q
    # v = qq x e_x = (0, qq_z, -qq_y)
    vx = np.zeros(q.shape[0])
    vy = qq[:, 2]
    vz = -qq[:, 1]
    K = np.zeros((q.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2] = -vz, vy
    K[:, 1, 0], K[:, 1, 2] = vz, -vx
    K[:, 2, 0], K[:, 2, 1] = -vy, vx
    R = np.eye(3) + K + (K @ K) / (1.0 + qq[:, 0])[:, None, None]
    R[flip, :, :2] *= -1.0  # R = R' R_z(π): negate the first two columns
    return R


def ray_scale_triangles(
    triangles: np.ndarray, tri_normals: np.ndarray, tri_offsets: np.ndarray, directions: np.ndarray
) -> np.ndarray:
    """Boundary scale λ along each direction by the rotated-triangle method.

    Parameters
    ----------
    triangles : ndarray, shape (T, 3, 3)
        Facet triangles relative to the ray origin (from :func:`facet_triangles`).
    tri_normals : ndarray, shape (T, 3)
        Their outward unit normals.
    tri_offsets : ndarray, shape (T,)
        ``P1 . n`` per triangle (the facet offsets, exact zeros for facets
        through an origin on the boundary).
    directions : ndarray, shape (n, 3)
        Query directions r (any non-zero length).

    Returns
    -------
    ndarray, shape (n,)
        ``λ = t / |r|``; NaN where no triangle is hit (never for a set whose
        interior holds the origin).
    """
    n = directions.shape[0]
    T = triangles.shape[0]
    lengths = np.linalg.norm(directions, axis=1)
    q = directions / lengths[:, None]
    # Rotation is linear, so the rotated edge vectors P2 - P1 and P3 - P1 that
    # equation 7 uses are the rotations of the edges: rotate P1 and the edges.
    p1 = triangles[:, 0, :].T  # (3, T)
    e1 = (triangles[:, 1, :] - triangles[:, 0, :]).T
    e2 = (triangles[:, 2, :] - triangles[:, 0, :]).T
    # Equation 10's numerator P1 . n is invariant under the rotation; it is the
    # facet's offset, taken from the facets (exact 0 for an origin on the facet).
    numerator = tri_offsets
    out = np.empty(n)
    step = max(1, CHUNK_ELEMENTS // T)
    for start in range(0, n, step):
        stop = min(n, start + step)
        R = rodrigues_to_x(q[start:stop])  # (c, 3, 3)
        ry, rz = R[:, 1, :], R[:, 2, :]
        y1, z1 = zt.thin_matmul(ry, p1), zt.thin_matmul(rz, p1)  # (c, T) rotated P1
        y21, z21 = zt.thin_matmul(ry, e1), zt.thin_matmul(rz, e1)  # rotated P2 - P1
        y31, z31 = zt.thin_matmul(ry, e2), zt.thin_matmul(rz, e2)  # rotated P3 - P1
        nx = zt.thin_matmul(R[:, 0, :], tri_normals.T)  # x-component of the rotated normals
        with np.errstate(divide="ignore", invalid="ignore"):
            den = y21 * z31 - y31 * z21  # equation 7: (y2-y1)(z3-z1) - (y3-y1)(z2-z1)
            u = (z1 * y31 - y1 * z31) / den  # y1 (z1 - z3) + z1 (y3 - y1)
            v = (y1 * z21 - z1 * y21) / den  # z1 (y1 - y2) + y1 (z2 - z1)
            t = numerator / nx  # equation 10 with m = e_x: t = P1 . n / (m . n)
            # The positive-x side: a triangle can only be hit if it faces the ray
            # (rotated normal has x > 0); with the origin inside, such a facet's
            # plane is crossed at t >= 0, so no triangle behind the origin remains.
            hit = (nx > FACING_TOL) & (u >= -EDGE_TOL) & (v >= -EDGE_TOL) & (u + v <= 1.0 + EDGE_TOL)
        best = np.min(np.where(hit, t, np.inf), axis=1)
        out[start:stop] = np.where(np.isfinite(best), best, np.nan) / lengths[start:stop]  # equation 11
    return out
