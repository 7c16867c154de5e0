"""The paper's triangles solver (:mod:`alloc.geometry.triangles`): the trace of each ray (triangle, t, u, v,
clearance, stage), the second stage's choice, Rodrigues' rotation, the origin and zero-offset tolerances, the
solver's input checks.

Every expected number here is derived by hand (a tetrahedron whose hit face has
its incentre on the ray, a unit box, a triangulation with a hole) or computed
independently (float32 input against float64), never from the solver's own formulas.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import assert_message, random_set
from numpy.testing import assert_allclose, assert_array_equal

from alloc.errors import FlatSetError, InputError, NonFiniteError, OriginOutsideError, ShapeError
from alloc.geometry import AttainableMomentSet, uniform_directions
from alloc.geometry import triangles as pt


# ------------------------------------------------------------------ helpers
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


def test_rodrigues_at_a_right_angle_to_x_is_the_papers_formula():
    """q = (0, 0.6, 0.8): c = 0, so 1 + c = 1 and equation 6 applies as written: R = [[0, .6, .8], [-.6, .64, -.48],
    [-.8, -.48, .36]] (by hand from c I + [v]x + v v^T, v = (0, 0.8, -0.6))."""
    R = pt.rodrigues_to_x(np.array([[0.0, 0.6, 0.8]]))[0]
    assert_allclose(
        R, [[0.0, 0.6, 0.8], [-0.6, 0.64, -0.48], [-0.8, -0.48, 0.36]], atol=1e-16
    )


# ------------------------------------------------------- the solver's input
def test_paper_triangles_scale_messages_name_what_was_found():
    d = uniform_directions(5, 3, seed=1)
    with pytest.raises(InputError) as info:
        pt.paper_triangles_scale("not a set", d)
    assert_message(info, "ams", "AttainableMomentSet", "str")
    flat = AttainableMomentSet(
        np.array([[1.0, 0, 1], [0, 1, 1], [1, 1, 2]]), -np.ones(3), np.ones(3)
    )
    with pytest.raises(FlatSetError) as info:
        pt.paper_triangles_scale(flat, d)
    assert_message(info, "flat", "rank 2 < 3", "'hrep'")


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
    with pytest.raises(ShapeError) as info:
        pt.ray_scale_paper_triangles([[[1.0, 0, 0], [0, 1.0]]], d)
    assert_message(info, "triangles", "array of numbers", "float")
    with pytest.raises(ShapeError) as info:
        pt.ray_scale_paper_triangles(np.zeros((12, 3, 4)), np.ones((1, 4)))
    assert_message(info, "triangles", "(T, 3, 3)", "R^4", "3 coordinates")
    with pytest.raises(ShapeError) as info:
        pt.ray_scale_paper_triangles(cube[:2], d)
    assert_message(info, "triangles", "2 triangles", "at least 4")
    bad = cube.copy()
    bad[1, 2, 0] = np.nan
    bad[3, 0, 1] = np.inf
    with pytest.raises(NonFiniteError) as info:
        pt.ray_scale_paper_triangles(bad, d)
    assert_message(info, "triangles", "finite", "nan", "(1, 2, 0)")
    flat = cube.copy()
    flat[2, 2] = flat[2, 1]
    with pytest.raises(InputError) as info:
        pt.ray_scale_paper_triangles(flat, d)
    assert_message(info, "triangles[2]", "zero area")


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
            with pytest.raises(InputError) as info:
                pt.trace_paper_triangles(tris, [[1.0, 0, 0]])
            assert_message(info, "triangles[1]", "zero area")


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
    with pytest.raises(OriginOutsideError) as info:
        pt.ray_scale_paper_triangles(cube - [1.0 + 5e-9, 0, 0], [[1.0, 0, 0]])
    assert_message(info, "origin", "outside", "5e-09", "triangle", "inside the set")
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
