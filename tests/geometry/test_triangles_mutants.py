"""Value tests of the paper's triangles solver that the mutation run of alloc/geometry/triangles.py asked for.

Every expected number here is derived by hand (a tetrahedron whose hit face has
its incentre on the ray, a unit box, a triangulation with a hole) or computed
independently (the mapped box corners against qhull's vertices, float32 input
against float64), never from the solver's own formulas.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
import scipy.spatial
from conftest import random_set
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial import ConvexHull, QhullError

from alloc.errors import (
    AllocError,
    BoundsError,
    FlatSetError,
    InputError,
    NonFiniteError,
    OriginOutsideError,
    ShapeError,
)
from alloc.geometry import AttainableMomentSet, uniform_directions
from alloc.geometry import triangles as pt
from alloc.geometry import triangulation as tg
from alloc.rays import boundary_scale


# ------------------------------------------------------------------ helpers
def tris_of(ams: AttainableMomentSet, **options: str) -> np.ndarray:
    return pt.hull_triangles(ams.B, ams.u_min, ams.u_max, ams.origin, **options)


def outward(tri: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """The triangle with its vertices ordered so that (P2 - P1) x (P3 - P1) points away from ``inside``."""
    n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    return tri if n @ (tri[0] - inside) > 0 else tri[[0, 2, 1]]


def tetrahedron(front: np.ndarray, apex: np.ndarray) -> np.ndarray:
    """The four outward triangles of the tetrahedron with a front face and an apex (origin strictly inside)."""
    inside = (front.sum(axis=0) + apex) / 4
    a, b, c = front
    faces = [np.array(f) for f in ([a, b, c], [a, b, apex], [b, c, apex], [c, a, apex])]
    return np.array([outward(f, inside) for f in faces])


#: Circumradius of the equilateral front face; its inradius is half of it (hand value).
R0 = 0.4


def incentre_tetrahedron(
    angle: float = 0.3, centre: tuple[float, float] = (0.0, 0.0)
) -> np.ndarray:
    """Front face: an equilateral triangle in the plane x = 1 (circumradius 0.4) centred on (1, *centre), turned by
    ``angle`` in its plane so that no edge is parallel to the y or z axis; apex (-20, *centre) far behind, so the
    origin stays inside for a centre up to 0.95 of the inradius off the x axis and no side face faces e_x."""
    phi = angle + np.array(
        [np.pi / 2, np.pi / 2 + 2 * np.pi / 3, np.pi / 2 + 4 * np.pi / 3]
    )
    front = np.column_stack(
        [np.ones(3), centre[0] + R0 * np.cos(phi), centre[1] + R0 * np.sin(phi)]
    )
    return tetrahedron(front, np.array([-20.0, *centre]))


# ------------------------------------------------------------------ the trace
def test_clearance_of_a_ray_through_the_incentre_is_the_inradius():
    """Ray e_x through the incentre of an equilateral face: λ = 1, u = v = 1/3, clearance = inradius 0.2, stage 1.

    The three clearances are equal there, so a wrong length of any one of the three
    projected edges changes the smallest; the edges' y and z components are all
    below 1 in size and non-zero (turned face).
    """
    tris = incentre_tetrahedron()
    for d in ([1.0, 0.0, 0.0], [2.5, 0.0, 0.0]):
        tr = pt.trace_paper_triangles(tris, [d])
        assert tr.triangle.tolist() == [0]
        assert tr.exact_pass.tolist() == [True]
        assert_allclose(tr.t, [1.0], rtol=1e-15)
        assert_allclose(tr.scale, [1.0 / d[0]], rtol=1e-15)
        assert_allclose(tr.u, [1 / 3], rtol=1e-14)
        assert_allclose(tr.v, [1 / 3], rtol=1e-14)
        assert_allclose(tr.clearance, [R0 / 2], rtol=1e-14)


@pytest.mark.parametrize("edge", range(3))
def test_clearance_next_to_each_edge_is_the_distance_to_that_edge(edge):
    """The origin 0.9 of the way from the face's centre to the midpoint of one edge (ray e_x): clearance 0.1 r = 0.02.

    Distances to the two other edges are r + 0.45 r (their normals are 120 degrees off), so the clearance is the
    distance to the near edge, computed from that edge's own projected length.
    """
    angle = 0.3
    # The midpoint direction of edge ``edge`` (between vertices edge and edge + 1) is halfway between their angles.
    mid = angle + np.pi / 2 + (2 * edge + 1) * np.pi / 3
    centre = (-0.9 * (R0 / 2) * np.cos(mid), -0.9 * (R0 / 2) * np.sin(mid))
    tris = incentre_tetrahedron(angle, centre)
    tr = pt.trace_paper_triangles(tris, [[1.0, 0.0, 0.0]])
    assert tr.triangle.tolist() == [0] and tr.exact_pass.tolist() == [True]
    assert_allclose(tr.scale, [1.0], rtol=1e-15)
    assert_allclose(tr.clearance, [0.1 * R0 / 2], rtol=1e-12)


def test_clearance_of_a_ray_through_a_vertex_is_zero():
    """A ray through a vertex of the front face (where it meets two side faces): λ = 1, clearance 0."""
    tris = incentre_tetrahedron()
    d = tris[0, 0]  # a vertex of the front face
    tr = pt.trace_paper_triangles(tris, [d])
    assert tr.triangle[0] >= 0
    assert_allclose(tr.scale, [1.0], rtol=1e-15)
    assert abs(tr.clearance[0]) <= 1e-15


def test_trace_dtypes_and_a_hole():
    """Arrays of the documented dtypes; a ray through a removed triangle has no exit: NaN, -1, repr counts it."""
    cube = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    d = np.concatenate([cube.mean(axis=1)[:3], [[1.0, 0.3, 0.2]]])
    holed = cube[
        1:
    ]  # triangle 0 removed: the ray through its centroid meets no triangle
    full = pt.trace_paper_triangles(cube, d)
    assert full.triangle[0] == 0
    assert repr(full) == "PaperTrace(n=4, failed=0)"
    tr = pt.trace_paper_triangles(holed, d)
    assert tr.triangle.dtype == np.intp and tr.exact_pass.dtype == np.bool_
    for name in ("scale", "t", "u", "v", "clearance"):
        assert getattr(tr, name).dtype == np.float64, name
    assert tr.triangle[0] == -1
    assert np.isnan(tr.scale[0]) and np.isnan(tr.t[0]) and np.isnan(tr.clearance[0])
    assert np.isnan(tr.u[0]) and np.isnan(tr.v[0])
    assert not tr.exact_pass[0]
    assert np.all(tr.triangle[1:] >= 0)
    assert_allclose(tr.scale[1:], full.scale[1:], rtol=0)
    assert repr(tr) == "PaperTrace(n=4, failed=1)"


def test_a_fresh_trace_is_empty():
    """PaperTrace(n): λ, t, u, v and clearances NaN (float64), triangle -1 (intp), exact_pass False (bool)."""
    tr = pt.PaperTrace(3)
    assert_array_equal(tr.triangle, [-1, -1, -1])
    assert tr.triangle.dtype == np.intp
    assert tr.exact_pass.dtype == np.bool_ and not tr.exact_pass.any()
    for name in ("scale", "t", "u", "v", "clearance"):
        arr = getattr(tr, name)
        assert (
            arr.dtype == np.float64 and arr.shape == (3,) and np.all(np.isnan(arr))
        ), name
    assert repr(tr) == "PaperTrace(n=3, failed=3)"


# ------------------------------------------------------------------ rotation
def test_rodrigues_computes_in_float64_whatever_the_input_dtype():
    """float32 unit vectors give the rotations of the same values in float64 (to 1e-15), not float32 rounding."""
    q32 = uniform_directions(200, 3, seed=3).astype(np.float32)
    q64 = q32.astype(np.float64)
    R = pt.rodrigues_to_x(q32)
    assert R.dtype == np.float64
    assert_allclose(R, pt.rodrigues_to_x(q64), rtol=0, atol=1e-15)
    # Integer unit vectors: the axis rotations, exactly.
    R_int = pt.rodrigues_to_x(np.array([[0, 1, 0], [-1, 0, 0]]))
    assert R_int.dtype == np.float64
    assert_allclose(R_int[0] @ [0.0, 1.0, 0.0], [1.0, 0, 0], atol=1e-16)
    assert_allclose(R_int[1] @ [-1.0, 0.0, 0.0], [1.0, 0, 0], atol=1e-16)


# ------------------------------------------------------------------ the hull
def test_box_corners_are_every_corner_once():
    """2^m rows, each a distinct corner (every coordinate at one of its two limits), for m = 1..5."""
    for m in range(1, 6):
        lo = -np.arange(1.0, m + 1)
        hi = 10.0 * np.arange(1.0, m + 1)
        corners = tg._box_corners(lo, hi)
        assert corners.shape == (2**m, m)
        assert np.all((corners == lo) | (corners == hi))
        assert np.unique(corners, axis=0).shape[0] == 2**m


def test_minkowski_points_are_exactly_the_vertices():
    """Generic m generators in R^3: m (m - 1) + 2 vertices, the same points as qhull's vertices of all 2^m corners."""
    for m in (4, 6, 9):
        ams = random_set(3, m, seed=30 + m)
        G, c = ams.generators, ams.centre
        pts = tg._minkowski_points(G, c)
        assert pts.shape == (m * (m - 1) + 2, 3)
        corners = tg._box_corners(ams.u_min, ams.u_max) @ ams.B.T
        ref = corners[ConvexHull(corners).vertices]
        # Each Minkowski vertex is a box corner to rounding, and every hull vertex is found.
        dist = np.linalg.norm(pts[:, None, :] - ref[None, :, :], axis=2)
        assert np.max(np.min(dist, axis=1)) <= 1e-13 * ams.size
        assert np.max(np.min(dist, axis=0)) <= 1e-13 * ams.size


def test_minkowski_points_skip_zero_generators_and_keep_the_rest():
    """A zero generator between non-zero ones (after the three pivots): the later generators still count."""
    G = np.array(
        [
            [1.0, 0.0, 0.0, 0.0, 0.3, 0.2],
            [0.0, 1.0, 0.0, 0.0, 0.4, -0.3],
            [0.0, 0.0, 1.0, 0.0, -0.2, 0.5],
        ]
    )
    c = np.array([0.1, -0.2, 0.3])
    pts = tg._minkowski_points(G, c)
    signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6, indexing="ij")).reshape(6, -1).T
    corners = c + signs @ G.T
    ref = np.unique(np.round(corners[ConvexHull(corners).vertices], 12), axis=0)
    assert_allclose(np.unique(np.round(pts, 12), axis=0), ref, atol=1e-12)
    assert ref.shape[0] == 5 * 4 + 2  # five non-zero generic generators


def test_vertices_minkowski_with_a_zero_column_agrees_with_corners():
    """hull_triangles(vertices='minkowski') with a zero column of B before others: the same λ as the corners."""
    rng = np.random.default_rng(5)
    B = rng.standard_normal((3, 7))
    B[:, 3] = 0.0
    ams = AttainableMomentSet(B, -np.ones(7), np.ones(7))
    d = uniform_directions(300, 3, seed=2)
    lam = pt.ray_scale_paper_triangles(
        pt.hull_triangles(B, -np.ones(7), np.ones(7), vertices="corners"), d
    )
    mink = pt.ray_scale_paper_triangles(
        pt.hull_triangles(B, -np.ones(7), np.ones(7), vertices="minkowski"), d
    )
    assert_allclose(mink, lam, rtol=1e-14)
    assert_allclose(lam, boundary_scale(ams, d, method="hrep"), rtol=1e-12)


@pytest.mark.parametrize(
    ("message", "expected"),
    [
        (
            "QH6154 initial simplex is flat\nsecond line",
            "QH6154 initial simplex is flat",
        ),
        ("   ", "no message"),
    ],
)
def test_a_qhull_failure_is_one_line_naming_the_points(monkeypatch, message, expected):
    """qhull failing inside the Minkowski pruning: AllocError 'qhull failed on N points of the set: <first line>'."""

    def failing_hull(points, *args, **kwargs):
        raise QhullError(message)

    monkeypatch.setattr(scipy.spatial, "ConvexHull", failing_hull)
    G = np.array([[1.0, 0, 0, 0.3], [0, 1.0, 0, 0.4], [0, 0, 1.0, 0.5]])
    with pytest.raises(AllocError) as info:
        tg._minkowski_points(G, np.zeros(3))
    assert str(info.value) == f"qhull failed on 16 points of the set: {expected}"
    with pytest.raises(AllocError) as info:
        pt.hull_triangles(G, -np.ones(4), np.ones(4), vertices="corners")
    assert str(info.value) == f"qhull failed on the 16 points of the set: {expected}"


# ------------------------------------------------------------------ messages
def test_paper_triangles_scale_messages_name_what_was_found():
    d = uniform_directions(5, 3, seed=1)
    with pytest.raises(
        InputError, match="^ams must be an AttainableMomentSet; got str$"
    ):
        pt.paper_triangles_scale("not a set", d)
    flat = AttainableMomentSet(
        np.array([[1.0, 0, 1], [0, 1, 1], [1, 1, 2]]), -np.ones(3), np.ones(3)
    )
    with pytest.raises(FlatSetError, match=r"flat \(rank 2 < 3\): use 'hrep'$"):
        pt.paper_triangles_scale(flat, d)


# ------------------------------------------------------- the solver's input
def test_triangles_are_read_as_float64():
    """float32 triangles give the λ of the same values in float64 (to 1e-15), not float32 arithmetic."""
    ams = random_set(3, 6, seed=9)
    tris32 = pt.hull_triangles(ams.B, ams.u_min, ams.u_max, ams.origin).astype(
        np.float32
    )
    d = uniform_directions(200, 3, seed=4)
    assert_allclose(
        pt.ray_scale_paper_triangles(tris32, d),
        pt.ray_scale_paper_triangles(tris32.astype(np.float64), d),
        rtol=1e-15,
    )


def test_solver_input_messages():
    """Each malformed input named with what was found: unreadable, vertices in R^4, too few, non-finite, zero area."""
    cube = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    d = [[1.0, 0.2, 0.1]]
    with pytest.raises(
        ShapeError,
        match=r"^triangles must be an array of numbers; numpy cannot read it as float \(",
    ):
        pt.ray_scale_paper_triangles([[[1.0, 0, 0], [0, 1.0]]], d)
    with pytest.raises(
        ShapeError,
        match=r"^triangles must have shape \(T, 3, 3\); got vertices in R\^4: "
        r"the paper's triangles solver works in R\^3 only \(expected 3 coordinates\)$",
    ):
        pt.ray_scale_paper_triangles(np.zeros((12, 3, 4)), np.ones((1, 4)))
    with pytest.raises(
        ShapeError,
        match=r"^triangles holds 2 triangles; a closed surface in R\^3 needs at least 4$",
    ):
        pt.ray_scale_paper_triangles(cube[:2], d)
    bad = cube.copy()
    bad[1, 2, 0] = np.nan
    bad[3, 0, 1] = np.inf
    with pytest.raises(
        NonFiniteError,
        match=r"^triangles must be finite; found nan at index \(1, 2, 0\)$",
    ):
        pt.ray_scale_paper_triangles(bad, d)
    flat = cube.copy()
    flat[2, 2] = flat[2, 1]
    with pytest.raises(
        InputError, match=r"^triangles\[2\] has zero area \(its normal is undefined\)"
    ):
        pt.ray_scale_paper_triangles(flat, d)


def test_exactly_four_triangles_are_a_closed_surface():
    """The smallest closed surface, a tetrahedron (T = 4), is accepted: λ along e_x is 1 (its front face at x = 1)."""
    assert_allclose(
        pt.ray_scale_paper_triangles(incentre_tetrahedron(), [[1.0, 0, 0]]),
        [1.0],
        rtol=1e-15,
    )


def test_origin_tolerance_is_relative_to_the_largest_vertex_distance():
    """Cube [-1, 1]^3 seen from (1 + δ, 0, 0), scale |(-2 - δ, 1, 1)| = √6: refused for δ = 5e-9 > 1e-9 √6 (the
    message gives δ), accepted for δ = 1e-9 < 1e-9 √6 with λ(e_x) = 0 (snapped) and λ(-e_x) = 2 + δ."""
    cube = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    with pytest.raises(
        OriginOutsideError,
        match=r"^origin lies outside the triangulated set by 5e-09 beyond triangle \d+; "
        r"expected triangles relative to a point inside the set$",
    ):
        pt.ray_scale_paper_triangles(cube - [1.0 + 5e-9, 0, 0], [[1.0, 0, 0]])
    lam = pt.ray_scale_paper_triangles(
        cube - [1.0 + 1e-9, 0, 0], [[1.0, 0, 0], [-1.0, 0, 0]]
    )
    assert lam[0] == 0.0
    assert_allclose(lam[1], 2.0 + 1e-9, rtol=1e-15)


def test_zero_offset_snap_scales_with_the_set():
    """Cube [-1000, 1000]^3 seen from 1e-11 inside the face x = 1000 (1e-14 of the scale 1000 √3): λ(e_x) = 0
    exactly (an origin on the face), λ(-e_x) = 2000 - 1e-11."""
    cube = pt.hull_triangles(1000.0 * np.eye(3), -np.ones(3), np.ones(3))
    lam = pt.ray_scale_paper_triangles(
        cube - [1000.0 - 1e-11, 0, 0], [[1.0, 0, 0], [-1.0, 0, 0]]
    )
    assert lam[0] == 0.0
    assert_allclose(lam[1], 2000.0 - 1e-11, rtol=1e-15)


# ------------------------------------------------------ the second stage
def front_face(circumradius: float, angle: float = 0.3) -> np.ndarray:
    """An equilateral triangle in the plane x = 1 centred on the x axis, outward (+x)."""
    phi = angle + np.array(
        [np.pi / 2, np.pi / 2 + 2 * np.pi / 3, np.pi / 2 + 4 * np.pi / 3]
    )
    return outward(
        np.column_stack(
            [np.ones(3), circumradius * np.cos(phi), circumradius * np.sin(phi)]
        ),
        np.zeros(3),
    )


def test_two_triangles_enclosing_the_ray_the_deepest_is_taken():
    """Two coplanar front faces enclose the ray (stage 2): the larger one, inradius 0.25, is taken with clearance 0.25.

    Its edges are 0.5 √3 < 1 long, so a clearance computed as numerator times length instead of over it is smaller.
    """
    tris = np.concatenate([incentre_tetrahedron(), front_face(0.5)[None]])
    tr = pt.trace_paper_triangles(tris, [[1.0, 0.0, 0.0]])
    assert tr.exact_pass.tolist() == [False]
    assert tr.triangle.tolist() == [4]
    assert_allclose(tr.scale, [1.0], rtol=1e-15)
    assert_allclose(tr.clearance, [0.25], rtol=1e-14)
    assert_allclose([tr.u[0], tr.v[0]], [1 / 3, 1 / 3], rtol=1e-14)


def test_clearances_equal_to_the_tie_tolerance_go_to_the_squarest_triangle():
    """A tilted triangle (x = 1 + 0.75 z, m . n = 0.8) whose projection is the front face's grown by 5e-12 encloses
    the ray 1e-12 deeper; within TIE_TOL * scale (scale 20: bonus 2e-11 (m . n)) the square front face still wins."""
    tris = incentre_tetrahedron()
    front = tris[0]
    tilted = front.copy()
    tilted[:, 1:] *= 1 + 5e-12
    tilted[:, 0] = 1.0 + 0.75 * tilted[:, 2]
    tris = np.concatenate([tris, tilted[None]])
    assert_allclose(np.max(np.linalg.norm(tris, axis=2)), 20.0, rtol=1e-15)
    tr = pt.trace_paper_triangles(tris, [[1.0, 0.0, 0.0]])
    assert tr.exact_pass.tolist() == [False]
    assert tr.triangle.tolist() == [0]
    assert_allclose(tr.clearance, [R0 / 2], rtol=1e-14)
    assert_allclose(tr.scale, [1.0], rtol=1e-15)


def test_edge_tolerance_is_a_distance_relative_to_the_scale():
    """Cube [-1, 1]^3 with one triangle of the face x = 1 removed; rays through the face centre moved off the
    diagonal into the hole by 1e-9 (accepted: EDGE_TOL * scale = 1e-9 √3) and by 3e-9 (refused: NaN)."""
    cube = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    on_face = np.flatnonzero(np.all(cube[:, :, 0] == 1.0, axis=1))
    gone, kept = cube[on_face[0]], cube[on_face[1]]
    holed = np.delete(cube, on_face[0], axis=0)
    # The unit vector in the face plane, perpendicular to the shared diagonal, pointing into the removed triangle.
    shared = np.array([v for v in kept if any(np.array_equal(v, w) for w in gone)])
    assert shared.shape == (2, 3)
    third = next(v for v in gone if not any(np.array_equal(v, w) for w in shared))
    along = (shared[1] - shared[0]) / np.linalg.norm(shared[1] - shared[0])
    into = third - shared[0] - ((third - shared[0]) @ along) * along
    into /= np.linalg.norm(into)
    d = np.array([[1.0, 0, 0] + 1e-9 * into, [1.0, 0, 0] + 3e-9 * into])
    tr = pt.trace_paper_triangles(holed, d)
    assert tr.triangle[0] >= 0 and tr.triangle[1] == -1
    assert_allclose(tr.scale[0], 1.0, rtol=1e-15)
    assert_allclose(tr.clearance[0], -1e-9, rtol=1e-6)
    assert np.isnan(tr.scale[1])


def test_a_ray_leaving_through_the_edge_of_a_boundary_origin_face_passes_stage_one():
    """Box [0, 1]^3 from (0.5, 0.5, 0) on its face z = 0, ray e_x: it meets the edge of the face x = 1 (numerator
    exactly 0) and one facing triangle holds it: stage 1, λ = 0.5, clearance 0."""
    tris = pt.hull_triangles(np.eye(3), np.zeros(3), np.ones(3), [0.5, 0.5, 0.0])
    tr = pt.trace_paper_triangles(tris, [[1.0, 0.0, 0.0]])
    assert tr.exact_pass.tolist() == [True]
    assert tr.scale.tolist() == [0.5]
    assert tr.clearance.tolist() == [0.0]


def test_degenerate_projected_edges_raise_no_warnings():
    """Ray e_x through the centre of the cube's face x = 1 (on its diagonal: stage 2): the side faces' edges along
    x project to points (0 / 0 in their clearances), silently; λ = 1."""
    cube = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    # An extra triangle in the plane z = 0.5 with an edge (-2, 1e-170, 0): its projected length underflows to 0
    # while its numerator 0.5e-170 does not (x / 0 in its clearance).
    tiny = np.array([[[1.0, 0.0, 0.5], [0.0, 0.9, 0.5], [-1.0, 1e-170, 0.5]]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tr = pt.trace_paper_triangles(cube, [[1.0, 0.0, 0.0]])
        tr_tiny = pt.trace_paper_triangles(
            np.concatenate([cube, outward(tiny[0], np.zeros(3))[None]]), [[1.0, 0, 0]]
        )
    assert tr.exact_pass.tolist() == [False] and tr_tiny.exact_pass.tolist() == [False]
    assert tr.scale.tolist() == [1.0] and tr_tiny.scale.tolist() == [1.0]


def test_a_triangle_behind_the_origin_is_never_the_exit():
    """A ray through a hole (3e-9 off the kept triangle's edge: refused) also passes, behind the origin, through a
    back-facing sliver whose clearance is only -1e-10: it is not a candidate (it faces away), λ stays NaN."""
    cube = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    on_face = np.flatnonzero(np.all(cube[:, :, 0] == 1.0, axis=1))
    gone, kept = cube[on_face[0]], cube[on_face[1]]
    shared = np.array([v for v in kept if any(np.array_equal(v, w) for w in gone)])
    third = next(v for v in gone if not any(np.array_equal(v, w) for w in shared))
    along = (shared[1] - shared[0]) / np.linalg.norm(shared[1] - shared[0])
    into = third - shared[0] - ((third - shared[0]) @ along) * along
    into /= np.linalg.norm(into)
    d = np.array([1.0, 0, 0]) + 3e-9 * into
    behind = -d / d[0]  # where the ray's line meets the back face x = -1
    sliver = behind + np.array(
        [[0.0, -1e-10, 1e-10], [0.0, -1e-10, -1e-10], [0.0, 0.5, 0.0]]
    )
    tris = np.concatenate(
        [np.delete(cube, on_face[0], axis=0), outward(sliver, np.zeros(3))[None]]
    )
    tr = pt.trace_paper_triangles(tris, [d])
    assert tr.triangle.tolist() == [-1]
    assert np.isnan(tr.scale[0])


def test_a_ray_that_faces_no_triangle_has_no_exit_silently():
    """Cube [-1, 1]^3 without its face x = 1, a triangle of the face y = 1 first with its edge along x as P1P2:
    along e_x nothing faces the ray (m . n = 0 on the sides, -1 behind); λ NaN, triangle -1, and the divisions by
    the side triangle's m . n = 0 and zero projected area (t, u, v of a rejected row) raise no warnings."""
    cube = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    rest = cube[~np.all(cube[:, :, 0] == 1.0, axis=1)]
    side = int(np.flatnonzero(np.all(rest[:, :, 1] == 1.0, axis=1))[0])
    tri = rest[side]
    # Cycle the vertices (same orientation) until the edge P1P2 runs along x.
    for _ in range(3):
        if tri[1, 2] == tri[0, 2]:
            break
        tri = tri[[1, 2, 0]]
    assert tri[1, 2] == tri[0, 2] and tri[1, 1] == tri[0, 1]
    tris = np.concatenate([tri[None], np.delete(rest, side, axis=0)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tr = pt.trace_paper_triangles(tris, [[1.0, 0.0, 0.0]])
    assert tr.triangle.tolist() == [-1]
    assert np.all(np.isnan([tr.scale[0], tr.t[0], tr.u[0], tr.v[0], tr.clearance[0]]))


# ------------------------------------------------------ normals and heights
def test_heights_are_twice_the_area_over_the_longest_edge_whichever_edge_it_is():
    """Right triangles with legs 3 and 4 (area 6, hypotenuse 5): height 2.4 and unit normal ±e_z, with the
    hypotenuse as P1P2, P1P3 or P2P3; a point triangle has height 0."""
    tris = np.array(
        [
            [[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 0.0, 0.0]],  # P1P2 longest
            [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 4.0, 0.0]],  # P1P3 longest
            [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 4.0, 0.0]],  # P2P3 longest
            [[1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [1.0, 2.0, 3.0]],  # a point
        ]
    )
    normals, heights = tg._stable_normals(tris)
    assert_allclose(heights, [2.4, 2.4, 2.4, 0.0], rtol=1e-15, atol=0)
    assert_allclose(normals[:3], [[0, 0, -1.0], [0, 0, 1.0], [0, 0, 1.0]], atol=1e-16)


def test_zero_area_triangles_are_refused_without_warnings():
    """A collinear triangle (0 / 0 in its normal) and one of size 1e-160 (its cross product 1e-320 has a norm that
    underflows to 0: x / 0) are refused as zero area, with no floating-point warning on the way."""
    cube = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    collinear = cube.copy()
    collinear[1] = [[1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]]
    tiny = cube.copy()
    tiny[1] = [[0.0, 0, 1e-160], [1e-160, 0, 1e-160], [0, 1e-160, 1e-160]]
    for tris in (collinear, tiny):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with pytest.raises(InputError, match=r"^triangles\[1\] has zero area"):
                pt.trace_paper_triangles(tris, [[1.0, 0, 0]])


def test_hull_triangles_input_messages():
    with pytest.raises(ShapeError, match=r"^u_max has length 2; expected 3$"):
        pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(2))
    with pytest.raises(ShapeError, match=r"^origin has length 2; expected 3$"):
        pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3), [0.0, 0.0])
    with pytest.raises(
        BoundsError,
        match=r"^u_min must not exceed u_max; effector 2 has u_min = 1.5 > u_max = 0.25$",
    ):
        pt.hull_triangles(np.eye(3), [-1.0, -1.0, 1.5], [1.0, 1.0, 0.25])


# ------------------------------------------------------- sizes and sources
#: Generators of B = [[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]] with limits ±1: column lengths 1, 1, 1, √3 (size
#: Σ |g_j| = 3 + √3; row lengths √2, Frobenius √6); the facet spanned by g_1, g_2 is z = 2, through (0, 0, 2).
B_SIZE = np.array([[1.0, 0, 0, 1], [0, 1.0, 0, 1], [0, 0, 1.0, 1]])


@pytest.mark.parametrize("unit", [1.0, 1e-3])
def test_origin_tolerance_is_relative_to_the_sets_size(unit):
    """Origin (0, 0, 2 + δ) beyond the facet z = 2 by δ: accepted for δ = 0.9 e-9 (3 + √3), refused for δ = 1.1 e-9
    (3 + √3), in units of B; the same as AttainableMomentSet (B scaled by 1e-3: no floor of 1 on the size)."""
    B = unit * B_SIZE
    size = unit * (3 + np.sqrt(3.0))
    for factor, inside in ((0.9, True), (1.1, False)):
        origin = [0.0, 0.0, 2 * unit + factor * 1e-9 * size]
        if inside:
            tris = pt.hull_triangles(B, -np.ones(4), np.ones(4), origin)
            AttainableMomentSet(B, -np.ones(4), np.ones(4), origin=origin)
            assert pt.ray_scale_paper_triangles(tris, [[0, 0, 1.0]])[0] == 0.0
        else:
            with pytest.raises(OriginOutsideError, match="outside the set by"):
                pt.hull_triangles(B, -np.ones(4), np.ones(4), origin)
            with pytest.raises(OriginOutsideError):
                AttainableMomentSet(B, -np.ones(4), np.ones(4), origin=origin)


def test_origin_tolerance_counts_the_centre_of_a_set_far_from_zero():
    """B = I, u in [100, 101]: size max(Σ |g_j|, |c|_max) = 100.5; (101 + 5e-8, 100.5, 100.5) is accepted (5e-8 <
    1.005e-7), (101 + 2e-7, ...) refused, as by AttainableMomentSet."""
    lo, hi = np.full(3, 100.0), np.full(3, 101.0)
    pt.hull_triangles(np.eye(3), lo, hi, [101.0 + 5e-8, 100.5, 100.5])
    AttainableMomentSet(np.eye(3), lo, hi, origin=[101.0 + 5e-8, 100.5, 100.5])
    with pytest.raises(OriginOutsideError):
        pt.hull_triangles(np.eye(3), lo, hi, [101.0 + 2e-7, 100.5, 100.5])


def test_flat_sets_and_their_rank_in_the_message():
    """Rank 0 (no generator), rank 1 (one column), rank 2 of a rotated set 1e-12 thin relative to its 1e3 extent
    (sv 1e3, 1, 1e-9: flat relative to the largest singular value, not to the second)."""
    with pytest.raises(
        FlatSetError, match=r"\(the generators have rank 0 < 3\): use method 'hrep'$"
    ):
        pt.hull_triangles(np.eye(3), np.ones(3), np.ones(3))
    with pytest.raises(FlatSetError, match=r"rank 1 < 3"):
        pt.hull_triangles(
            np.array([[1.0, 0, 0], [0, 0, 0], [0, 0, 0]]), -np.ones(3), np.ones(3)
        )
    Q, _ = np.linalg.qr(np.array([[1.0, 2, 3], [-2, 1, 0.5], [0.3, -1, 2]]))
    for sv in ((1e3, 1.0, 1e-9), (1e3, 1e3, 1e-9)):
        B = Q @ np.diag(sv) @ Q.T
        assert AttainableMomentSet(B, -np.ones(3), np.ones(3)).is_flat
        with pytest.raises(FlatSetError, match=r"rank 2 < 3"):
            pt.hull_triangles(B, -np.ones(3), np.ones(3))


def test_a_set_in_mixed_units_is_full_dimensional_for_the_paper_solver_too():
    """B = diag(1e3, 1, 1e-9) (rows in very different units): AttainableMomentSet is full-dimensional and hrep gives
    λ(e_x) = 1e3, λ(e_z) = 1e-9; the paper's solver should agree, not call the set flat."""
    ams = AttainableMomentSet(np.diag([1e3, 1.0, 1e-9]), -np.ones(3), np.ones(3))
    assert not ams.is_flat
    assert_allclose(
        pt.paper_triangles_scale(ams, [[1.0, 0, 0], [0, 0, 1.0]]),
        [1e3, 1e-9],
        rtol=1e-12,
    )
    rng = np.random.default_rng(8)
    B = np.diag([1e3, 1.0, 1e-9]) @ rng.normal(size=(3, 7))  # rows in mixed units, generic directions
    mixed = AttainableMomentSet(B, -np.ones(7), np.ones(7))
    d = rng.normal(size=(200, 3)) * [1e3, 1.0, 1e-9]
    assert_allclose(pt.paper_triangles_scale(mixed, d), boundary_scale(mixed, d, method="hrep"), rtol=1e-8)


def _vertex_rows(tris: np.ndarray) -> set[tuple[float, ...]]:
    return {tuple(v) for v in tris.reshape(-1, 3)}


def test_vertices_auto_is_corners_up_to_12_effectors_and_minkowski_above():
    """The triangles' vertices are bit for bit the points of the source: the mapped corners B u (m = 12), the
    Minkowski sums (m = 13, and vertices='minkowski'), the set's closed-form vertices (vertices='ams')."""
    ams = random_set(3, 12, seed=1)
    corners = tg._box_corners(ams.u_min, ams.u_max) @ ams.B.T - ams.origin
    auto = tris_of(ams)
    assert _vertex_rows(auto) <= {tuple(v) for v in corners}
    assert np.array_equal(auto, tris_of(ams, vertices="corners"))
    ams = random_set(3, 13, seed=1)
    mink = {
        tuple(v) for v in tg._minkowski_points(ams.generators, ams.centre) - ams.origin
    }
    closed = {tuple(v) for v in np.asarray(ams.vertices) - ams.origin}
    assert (
        len(mink & closed) < len(mink) // 2
    )  # the two sources differ in their last bits
    assert _vertex_rows(tris_of(ams)) == mink
    assert _vertex_rows(tris_of(ams, vertices="minkowski")) == mink
    assert _vertex_rows(tris_of(ams, vertices="ams")) == closed
    assert _vertex_rows(tris_of(ams, vertices="corners")) <= {
        tuple(v) for v in tg._box_corners(ams.u_min, ams.u_max) @ ams.B.T - ams.origin
    }


def test_twenty_effectors_are_the_corner_limit():
    """vertices='corners' enumerates 2^20 corners for m = 20 (the limit, allowed): generic, m (m - 1) facets, two
    triangles each."""
    B = np.random.default_rng(0).standard_normal((3, 20))
    tris = pt.hull_triangles(B, -np.ones(20), np.ones(20), vertices="corners")
    assert tris.shape == (2 * 20 * 19, 3, 3)


def test_vertices_message_lists_the_sources():
    with pytest.raises(InputError) as info:
        pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3), vertices="qhull")
    assert (
        str(info.value)
        == "vertices must be one of 'auto', 'corners', 'minkowski', 'ams'; got 'qhull'"
    )


def test_vertices_ams_checks_the_origin_with_the_set():
    """vertices='ams' builds the AttainableMomentSet with the origin, so an origin outside is refused by the set
    itself (its message names the facet, by 1e-6 here) before any triangle exists."""
    with pytest.raises(
        OriginOutsideError,
        match=r"^origin lies outside the set by 1e-06 beyond the facet with normal",
    ):
        pt.hull_triangles(
            np.eye(3), -np.ones(3), np.ones(3), [1.0 + 1e-6, 0, 0], vertices="ams"
        )
    with pytest.raises(
        OriginOutsideError,
        match=r"^origin lies outside the set by 1e-06 beyond the triangle",
    ):
        pt.hull_triangles(
            np.eye(3), -np.ones(3), np.ones(3), [1.0 + 1e-6, 0, 0], vertices="corners"
        )


def test_sliver_triangles_above_the_degenerate_tolerance_are_kept():
    """m = 5, columns 0 and 1 parallel to 1e-12: qhull gives all m (m - 1) = 20 parallelograms, the sliver one with
    triangles 1.4e-13 of the scale high (largest vertex distance; above DEGENERATE_TOL = 1e-13, below 1e-13 times
    the vertices' Frobenius norm): 40 triangles kept, also with B scaled by 1e-3 (the tolerance is relative)."""
    rng = np.random.default_rng(3)
    B = rng.standard_normal((3, 5))
    B[:, 1] = B[:, 0] + 1e-12 * rng.standard_normal(3)
    for unit in (1.0, 1e-3):
        tris = pt.hull_triangles(unit * B, -np.ones(5), np.ones(5))
        assert tris.shape == (40, 3, 3), unit
        _, heights = tg._stable_normals(tris)
        scale = np.max(np.linalg.norm(tris, axis=2))
        assert 1e-13 * scale < np.min(heights) < 2e-13 * scale


def test_origin_outside_message_gives_the_normal_to_four_decimals():
    """Origin 1e-6 beyond the facet of B_SIZE with normal (0, -1, 1)/√2 (through (0, -1, 1), offset √2)."""
    origin = np.array([0.0, -1.0, 1.0]) + 1e-6 * np.array([0.0, -1.0, 1.0]) / np.sqrt(
        2.0
    )
    with pytest.raises(OriginOutsideError) as info:
        pt.hull_triangles(B_SIZE, -np.ones(4), np.ones(4), origin)
    message = str(info.value)
    assert re.match(
        r"^origin lies outside the set by 1e-06 beyond the triangle with normal \[.*-0\.7071 +0\.7071\]; "
        r"expected a point B u with u_min <= u <= u_max$",
        message,
    ), message


def test_rodrigues_at_a_right_angle_to_x_is_the_papers_formula():
    """q = (0, 0.6, 0.8): c = 0, so 1 + c = 1 and equation 6 applies as written: R = [[0, .6, .8], [-.6, .64, -.48],
    [-.8, -.48, .36]] (by hand from c I + [v]x + v v^T, v = (0, 0.8, -0.6))."""
    R = pt.rodrigues_to_x(np.array([[0.0, 0.6, 0.8]]))[0]
    assert_allclose(
        R, [[0.0, 0.6, 0.8], [-0.6, 0.64, -0.48], [-0.8, -0.48, 0.36]], atol=1e-16
    )
