"""The set triangulated by qhull for the paper's solver (:func:`alloc.geometry.triangulation.hull_triangles`): the
box corners and pruned Minkowski sums it sends to qhull, the vertex sources, stable normals and heights, the
origin and flatness tests relative to the set's size, its input checks and messages.

Every expected number here is derived by hand (a unit box, right triangles, a facet through a known point) or
computed independently (the mapped box corners against qhull's vertices), never from the triangulation's own formulas.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.spatial
from conftest import assert_message, hull_triangles_of, random_set
from numpy.testing import assert_allclose
from scipy.spatial import ConvexHull, QhullError

from alloc.errors import AllocError, BoundsError, FlatSetError, InputError, OriginOutsideError, ShapeError
from alloc.geometry import AttainableMomentSet, uniform_directions
from alloc.geometry import triangles as pt
from alloc.geometry import triangulation as tg
from alloc.geometry.hull import box_corners
from alloc.rays import boundary_scale

#: Generators of B = [[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]] with limits ±1: column lengths 1, 1, 1, √3 (size
#: Σ |g_j| = 3 + √3; row lengths √2, Frobenius √6); the facet spanned by g_1, g_2 is z = 2, through (0, 0, 2).
B_SIZE = np.array([[1.0, 0, 0, 1], [0, 1.0, 0, 1], [0, 0, 1.0, 1]])


def _vertex_rows(tris: np.ndarray) -> set[tuple[float, ...]]:
    return {tuple(v) for v in tris.reshape(-1, 3)}


# ------------------------------------------------------------ points sent to qhull
def test_minkowski_points_are_exactly_the_vertices():
    """Generic m generators in R^3: m (m - 1) + 2 vertices, the same points as qhull's vertices of all 2^m corners."""
    for m in (4, 6, 9):
        ams = random_set(3, m, seed=30 + m)
        G, c = ams.generators, ams.centre
        pts = tg._minkowski_points(G, c)
        assert pts.shape == (m * (m - 1) + 2, 3)
        corners = box_corners(ams.u_min, ams.u_max) @ ams.B.T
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
        tg.hull_triangles(B, -np.ones(7), np.ones(7), vertices="corners"), d
    )
    mink = pt.ray_scale_paper_triangles(
        tg.hull_triangles(B, -np.ones(7), np.ones(7), vertices="minkowski"), d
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
    assert_message(info, "qhull failed", "16 points", expected)
    assert "\n" not in str(info.value)
    with pytest.raises(AllocError) as info:
        tg.hull_triangles(G, -np.ones(4), np.ones(4), vertices="corners")
    assert_message(info, "qhull failed", "16 points", expected)
    assert "\n" not in str(info.value)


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


def test_sliver_triangles_above_the_degenerate_tolerance_are_kept():
    """m = 5, columns 0 and 1 parallel to 1e-12: qhull gives all m (m - 1) = 20 parallelograms, the sliver one with
    triangles 1.4e-13 of the scale high (largest vertex distance; above DEGENERATE_TOL = 1e-13, below 1e-13 times
    the vertices' Frobenius norm): 40 triangles kept, also with B scaled by 1e-3 (the tolerance is relative)."""
    rng = np.random.default_rng(3)
    B = rng.standard_normal((3, 5))
    B[:, 1] = B[:, 0] + 1e-12 * rng.standard_normal(3)
    for unit in (1.0, 1e-3):
        tris = tg.hull_triangles(unit * B, -np.ones(5), np.ones(5))
        assert tris.shape == (40, 3, 3), unit
        edges = np.stack([tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 1], tris[:, 0] - tris[:, 2]], axis=1)
        area2 = np.linalg.norm(np.cross(edges[:, 0], -edges[:, 2]), axis=1)
        heights = area2 / np.max(np.linalg.norm(edges, axis=2), axis=1)  # twice the area over the longest edge
        scale = np.max(np.linalg.norm(tris, axis=2))
        assert 1e-13 * scale < np.min(heights) < 2e-13 * scale


# ------------------------------------------------------------------ input checks
def test_hull_triangles_input_messages():
    with pytest.raises(ShapeError) as info:
        tg.hull_triangles(np.eye(3), -np.ones(3), np.ones(2))
    assert_message(info, "u_max", "length 2", "3")
    with pytest.raises(ShapeError) as info:
        tg.hull_triangles(np.eye(3), -np.ones(3), np.ones(3), [0.0, 0.0])
    assert_message(info, "origin", "length 2", "3")
    with pytest.raises(BoundsError) as info:
        tg.hull_triangles(np.eye(3), [-1.0, -1.0, 1.5], [1.0, 1.0, 0.25])
    assert_message(info, "effector 2", "u_min = 1.5", "u_max = 0.25")


def test_vertices_message_lists_the_sources():
    with pytest.raises(InputError) as info:
        tg.hull_triangles(np.eye(3), -np.ones(3), np.ones(3), vertices="qhull")
    assert_message(info, "vertices", "'auto', 'corners', 'minkowski', 'ams'", "'qhull'")


# ------------------------------------------------------- sizes and sources
@pytest.mark.parametrize("unit", [1.0, 1e-3])
def test_origin_tolerance_is_relative_to_the_sets_size(unit):
    """Origin (0, 0, 2 + δ) beyond the facet z = 2 by δ: accepted for δ = 0.9 e-9 (3 + √3), refused for δ = 1.1 e-9
    (3 + √3), in units of B; the same as AttainableMomentSet (B scaled by 1e-3: no floor of 1 on the size)."""
    B = unit * B_SIZE
    size = unit * (3 + np.sqrt(3.0))
    for factor, inside in ((0.9, True), (1.1, False)):
        origin = [0.0, 0.0, 2 * unit + factor * 1e-9 * size]
        if inside:
            tris = tg.hull_triangles(B, -np.ones(4), np.ones(4), origin)
            AttainableMomentSet(B, -np.ones(4), np.ones(4), origin=origin)
            assert pt.ray_scale_paper_triangles(tris, [[0, 0, 1.0]])[0] == 0.0
        else:
            with pytest.raises(OriginOutsideError, match="outside the set by"):
                tg.hull_triangles(B, -np.ones(4), np.ones(4), origin)
            with pytest.raises(OriginOutsideError):
                AttainableMomentSet(B, -np.ones(4), np.ones(4), origin=origin)


def test_origin_tolerance_counts_the_centre_of_a_set_far_from_zero():
    """B = I, u in [100, 101]: size max(Σ |g_j|, |c|_max) = 100.5; (101 + 5e-8, 100.5, 100.5) is accepted (5e-8 <
    1.005e-7), (101 + 2e-7, ...) refused, as by AttainableMomentSet."""
    lo, hi = np.full(3, 100.0), np.full(3, 101.0)
    tg.hull_triangles(np.eye(3), lo, hi, [101.0 + 5e-8, 100.5, 100.5])
    AttainableMomentSet(np.eye(3), lo, hi, origin=[101.0 + 5e-8, 100.5, 100.5])
    with pytest.raises(OriginOutsideError):
        tg.hull_triangles(np.eye(3), lo, hi, [101.0 + 2e-7, 100.5, 100.5])


def test_flat_sets_and_their_rank_in_the_message():
    """Rank 0 (no generator), rank 1 (one column), rank 2 of a rotated set 1e-12 thin relative to its 1e3 extent
    (sv 1e3, 1, 1e-9: flat relative to the largest singular value, not to the second)."""
    with pytest.raises(FlatSetError) as info:
        tg.hull_triangles(np.eye(3), np.ones(3), np.ones(3))
    assert_message(info, "rank 0 < 3", "'hrep'")
    with pytest.raises(FlatSetError, match=r"rank 1 < 3"):
        tg.hull_triangles(
            np.array([[1.0, 0, 0], [0, 0, 0], [0, 0, 0]]), -np.ones(3), np.ones(3)
        )
    Q, _ = np.linalg.qr(np.array([[1.0, 2, 3], [-2, 1, 0.5], [0.3, -1, 2]]))
    for sv in ((1e3, 1.0, 1e-9), (1e3, 1e3, 1e-9)):
        B = Q @ np.diag(sv) @ Q.T
        assert AttainableMomentSet(B, -np.ones(3), np.ones(3)).is_flat
        with pytest.raises(FlatSetError, match=r"rank 2 < 3"):
            tg.hull_triangles(B, -np.ones(3), np.ones(3))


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


def test_vertices_auto_is_corners_up_to_12_effectors_and_minkowski_above():
    """The triangles' vertices are bit for bit the points of the source: the mapped corners B u (m = 12), the
    Minkowski sums (m = 13, and vertices='minkowski'), the set's closed-form vertices (vertices='ams')."""
    ams = random_set(3, 12, seed=1)
    corners = box_corners(ams.u_min, ams.u_max) @ ams.B.T - ams.origin
    auto = hull_triangles_of(ams)
    assert _vertex_rows(auto) <= {tuple(v) for v in corners}
    assert np.array_equal(auto, hull_triangles_of(ams, vertices="corners"))
    ams = random_set(3, 13, seed=1)
    mink = {
        tuple(v) for v in tg._minkowski_points(ams.generators, ams.centre) - ams.origin
    }
    closed = {tuple(v) for v in np.asarray(ams.vertices) - ams.origin}
    assert (
        len(mink & closed) < len(mink) // 2
    )  # the two sources differ in their last bits
    assert _vertex_rows(hull_triangles_of(ams)) == mink
    assert _vertex_rows(hull_triangles_of(ams, vertices="minkowski")) == mink
    assert _vertex_rows(hull_triangles_of(ams, vertices="ams")) == closed
    assert _vertex_rows(hull_triangles_of(ams, vertices="corners")) <= {
        tuple(v) for v in box_corners(ams.u_min, ams.u_max) @ ams.B.T - ams.origin
    }


def test_twenty_effectors_are_the_corner_limit():
    """vertices='corners' enumerates 2^20 corners for m = 20 (the limit, allowed): generic, m (m - 1) facets, two
    triangles each."""
    B = np.random.default_rng(0).standard_normal((3, 20))
    tris = tg.hull_triangles(B, -np.ones(20), np.ones(20), vertices="corners")
    assert tris.shape == (2 * 20 * 19, 3, 3)


def test_vertices_ams_checks_the_origin_with_the_set():
    """vertices='ams' builds the AttainableMomentSet with the origin, so an origin outside is refused by the set
    itself (its message names the facet, by 1e-6 here) before any triangle exists."""
    with pytest.raises(OriginOutsideError) as info:
        tg.hull_triangles(np.eye(3), -np.ones(3), np.ones(3), [1.0 + 1e-6, 0, 0], vertices="ams")
    assert_message(info, "origin", "outside", "1e-06", "facet")
    with pytest.raises(OriginOutsideError) as info:
        tg.hull_triangles(np.eye(3), -np.ones(3), np.ones(3), [1.0 + 1e-6, 0, 0], vertices="corners")
    assert_message(info, "origin", "outside", "1e-06", "triangle")


def test_origin_outside_message_gives_the_normal_to_four_decimals():
    """Origin 1e-6 beyond the facet of B_SIZE with normal (0, -1, 1)/√2 (through (0, -1, 1), offset √2)."""
    origin = np.array([0.0, -1.0, 1.0]) + 1e-6 * np.array([0.0, -1.0, 1.0]) / np.sqrt(
        2.0
    )
    with pytest.raises(OriginOutsideError) as info:
        tg.hull_triangles(B_SIZE, -np.ones(4), np.ones(4), origin)
    assert_message(info, "origin", "outside", "1e-06", "triangle", "u_min <= u <= u_max")
    assert re.search(r"\[.*-0\.7071 +0\.7071\]", str(info.value)), str(info.value)
