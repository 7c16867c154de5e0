"""AttainableMomentSet: closed-form facets, vertices, volume and support against qhull and brute force."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest
from conftest import assert_message, random_set
from numpy.testing import assert_allclose
from scipy.spatial import ConvexHull

from alloc import AttainableMomentSet
from alloc.errors import BoundsError, InputError, NonFiniteError, OriginOutsideError, ShapeError
from alloc.geometry.hull import box_corners


def corners(ams: AttainableMomentSet) -> np.ndarray:
    return box_corners(ams.u_min, ams.u_max) @ ams.B.T


@pytest.mark.parametrize("k,m", [(2, 5), (3, 4), (3, 8), (3, 12), (4, 6), (4, 10)])
def test_generic_facet_count_is_twice_binomial(k, m):
    """In general position every (k-1)-subset gives one facet pair: 2 C(m, k-1) facets."""
    ams = random_set(k, m, seed=k * 100 + m)
    assert ams.n_facets == 2 * comb(m, k - 1)
    assert_allclose(np.linalg.norm(ams.normals, axis=1), 1.0, rtol=0, atol=1e-14)
    assert np.all(ams.offsets > 0)


@pytest.mark.parametrize("k,m", [(2, 6), (3, 8), (3, 11), (4, 8)])
def test_vertices_and_volume_match_qhull(k, m):
    """Facet-wise vertices equal qhull's hull vertices of the 2^m corners; closed-form volume equals qhull's."""
    ams = random_set(k, m, seed=3 * m + k)
    pts = corners(ams)
    hull = ConvexHull(pts)
    expected = pts[hull.vertices]
    got = ams.vertices
    assert got.shape == expected.shape
    # every qhull vertex is one of ours
    dist = np.min(np.linalg.norm(expected[:, None, :] - got[None, :, :], axis=2), axis=1)
    assert np.max(dist) < 1e-12 * ams.size
    assert_allclose(ams.volume, hull.volume, rtol=1e-12)


def test_facets_support_every_corner_and_touch_the_set():
    """Each facet is a supporting hyperplane: no corner beyond it, at least k corners on it."""
    ams = random_set(3, 9, seed=11)
    pts = corners(ams) - ams.origin
    slack = ams.offsets[:, None] - ams.normals @ pts.T  # (F, 2^m)
    assert np.min(slack) > -1e-12 * ams.size
    on = np.sum(np.abs(slack) < 1e-10 * ams.size, axis=1)
    assert np.all(on >= 4)  # a parallelogram facet holds 4 corners


def test_support_matches_brute_force():
    """support(d) = max over the 2^m corners of d . x."""
    ams = random_set(4, 9, seed=5)
    d = np.random.default_rng(1).standard_normal((50, 4))
    assert_allclose(ams.support(d), np.max(d @ corners(ams).T, axis=1), rtol=1e-13)


def test_offsets_are_support_minus_origin():
    """The H-representation is relative to origin: offsets = support(normals) - normals . origin."""
    ams = random_set(3, 7, seed=8)
    assert_allclose(ams.offsets, ams.support(ams.normals) - ams.normals @ ams.origin, rtol=1e-13, atol=1e-14)


def test_contains_corners_and_rejects_outside():
    ams = random_set(3, 6, seed=2)
    pts = corners(ams)
    assert np.all(ams.contains(pts))
    centre = ams.centre
    assert not np.any(ams.contains(centre + 1.01 * (pts - centre)[ConvexHull(pts).vertices]))


def test_unit_cube_known_values():
    """B = I, limits ±1: 6 facets, 8 vertices, volume 8."""
    ams = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    assert ams.n_facets == 6
    assert len(ams.vertices) == 8
    assert ams.volume == pytest.approx(8.0, rel=1e-15)
    assert_allclose(np.sort(np.abs(ams.normals).sum(axis=1)), np.ones(6))


def test_degenerate_sets_match_qhull(degenerate_set):
    """Named hard cases: facets from the closed form bound exactly qhull's hull (vertices, volume)."""
    name, ams = degenerate_set
    pts = corners(ams)
    hull = ConvexHull(pts)
    assert_allclose(ams.volume, hull.volume, rtol=1e-9, err_msg=name)
    if name != "near-parallel-1e-9":  # qhull merges the 1e-9 sliver's vertices; ours keeps them
        assert len(ams.vertices) == len(hull.vertices), name
    slack = ams.offsets[:, None] - ams.normals @ (pts - ams.origin).T
    assert np.min(slack) > -1e-12 * ams.size, name
    # no duplicate facets: distinct normals stay distinct (the 1e-9 sliver's neighbours differ by ~1e-9)
    gaps = np.linalg.norm(ams.normals[:, None, :] - ams.normals[None, :, :], axis=2)
    np.fill_diagonal(gaps, np.inf)
    assert np.min(gaps) > 1e-11, name


def test_parallel_columns_merge_like_one_longer_generator():
    """Two parallel columns give the same set as their sum with the limits combined."""
    B = np.array([[1.0, 2.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    a = AttainableMomentSet(B, -np.ones(4), np.ones(4))
    b = AttainableMomentSet(np.eye(3), -np.array([3.0, 1, 1]), np.array([3.0, 1, 1]))
    assert a.n_facets == b.n_facets == 6
    assert a.volume == pytest.approx(b.volume)


def test_flat_set_has_rank_and_equalities():
    """Rank-deficient B: facets live in range(B), the complement is pinned by ± equality rows with offset 0."""
    B = np.array([[1.0, 0, 1, 2], [0, 1, 1, -1], [1, 1, 2, 1]])  # row 3 = row 1 + row 2
    ams = AttainableMomentSet(B, -np.ones(4), np.ones(4))
    assert ams.is_flat and ams.rank == 2
    assert ams.volume == 0.0
    eq = ams.normals[-2:]
    assert_allclose(ams.offsets[-2:], 0.0)
    assert_allclose(eq[0], -eq[1])
    assert_allclose(eq[0] @ B, 0.0, atol=1e-14)
    assert np.all(ams.contains(corners(ams)))
    assert not ams.contains([0.0, 0.0, 0.1])[0]


def test_zero_set_is_a_point():
    ams = AttainableMomentSet(np.zeros((3, 2)), [0.0, 0.0], [1.0, 1.0])
    assert ams.rank == 0 and ams.volume == 0.0
    assert_allclose(ams.vertices, [[0.0, 0.0, 0.0]])


def test_origin_on_boundary_is_allowed():
    ams = AttainableMomentSet([[1.0, 1.0], [1.0, -1.0]], [0.0, 0.0], [1.0, 1.0], origin=[0.0, 0.0])
    assert np.min(ams.offsets) == 0.0


def test_origin_outside_says_by_how_much():
    with pytest.raises(OriginOutsideError, match=r"outside the set by 0\.0707107"):
        AttainableMomentSet([[1.0, 1.0], [1.0, -1.0]], [0.0, 0.0], [1.0, 1.0], origin=[-0.1, 0.0])
    B = np.array([[1.0, 0, 1, 2], [0, 1, 1, -1], [1, 1, 2, 1]])
    with pytest.raises(OriginOutsideError, match=r"0\.288675 away from the set's affine hull"):
        AttainableMomentSet(B, -np.ones(4), np.ones(4), origin=[0, 0, 0.5])


@pytest.mark.parametrize(
    "args,error,pattern",
    [
        (([1.0, 2.0], [0, 0], [1, 1]), ShapeError, r"B must be 2-D"),
        ((np.ones((1, 3)), np.zeros(3), np.ones(3)), ShapeError, r"expected at least 2 generalized forces"),
        ((np.ones((3, 4)), np.zeros(3), np.ones(4)), ShapeError, r"u_min has length 3; expected 4"),
        ((np.ones((3, 4)), np.zeros(4), np.ones(5)), ShapeError, r"u_max has length 5; expected 4"),
        ((np.ones((3, 4)), np.ones(4), np.zeros(4)), BoundsError, r"effector 0 has u_min = 1 > u_max = 0"),
        ((np.full((3, 4), np.nan), np.zeros(4), np.ones(4)), NonFiniteError, r"B must be finite; found nan"),
        ((np.ones((3, 4)), [0, 0, -np.inf, 0], np.ones(4)), NonFiniteError, r"u_min must be finite"),
        ((np.ones((3, 4)), np.zeros(4), "abc"), ShapeError, r"u_max must be an array of numbers"),
    ],
)
def test_constructor_errors_name_the_argument(args, error, pattern):
    with pytest.raises(error, match=pattern):
        AttainableMomentSet(*args)


def test_origin_shape_error():
    with pytest.raises(ShapeError, match=r"origin has length 2; expected 3"):
        AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3), origin=[0.0, 0.0])


def test_set_is_read_only():
    ams = random_set(3, 5, seed=0)
    with pytest.raises(ValueError):
        ams.B[0, 0] = 1.0
    with pytest.raises(ValueError):
        ams.normals[0, 0] = 1.0
    with pytest.raises(AttributeError):
        ams.B = np.eye(3)


def test_generalized_cross_in_3d_is_numpys_cross_bit_for_bit():
    """The r = 3 fast path computes np.cross's products and differences exactly (facets, hence every λ, unchanged)."""
    from alloc.geometry.zonotope import _generalized_cross

    rng = np.random.default_rng(0)
    v = rng.normal(size=(20000, 3, 2)) * 10.0 ** rng.uniform(-8, 8, size=(20000, 1, 1))
    assert np.array_equal(_generalized_cross(v), np.cross(v[:, :, 0], v[:, :, 1]))


# ------------------------------------------------------------- contains: the tolerance
def test_contains_tolerance_is_in_moment_units_and_the_boundary_is_inside():
    """B = I, |u| <= 1: the cube [-1, 1]³ (size 3).  (1, 0, 0) is on a facet (violation exactly 0): inside with
    tol = 0.  (1.5, 0, 0) violates by 0.5: inside with tol = 0.6, outside with tol = 0.4.  The default tol is
    1e-9 x size = 3e-9: 2e-9 outside is inside, 4e-9 outside is not."""
    cube = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    assert cube.contains([1.0, 0.0, 0.0], tol=0.0)[0]
    assert cube.contains([0.2, 0.0, 0.0], tol=0.0)[0]
    assert cube.contains([1.5, 0.0, 0.0], tol=0.6)[0]
    assert not cube.contains([1.5, 0.0, 0.0], tol=0.4)[0]
    assert cube.contains([1 + 2e-9, 0.0, 0.0])[0]
    assert not cube.contains([1 + 4e-9, 0.0, 0.0])[0]


def test_contains_rejects_a_bad_tolerance_by_name():
    cube = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    with pytest.raises(InputError) as info:
        cube.contains([0.0, 0.0, 0.0], tol=-1.0)
    assert_message(info, "tol", "non-negative", "-1.0")
    with pytest.raises(InputError, match=r"\btol\b.*finite"):
        cube.contains([0.0, 0.0, 0.0], tol=float("nan"))
    with pytest.raises(InputError) as info:
        cube.contains([0.0, 0.0, 0.0], tol=[1.0, 2.0])
    assert_message(info, "tol", "scalar")


# ------------------------------------------------------------- box corners (the reference of these tests)
def test_box_corners_are_all_two_to_the_m_corners():
    """u in [0, 1] x [0, 2] x [-1, 1]: 8 distinct corners, each coordinate at one of its two limits."""
    corners = box_corners(np.array([0.0, 0.0, -1.0]), np.array([1.0, 2.0, 1.0]))
    assert corners.shape == (8, 3)
    want = {(a, b, c) for a in (0.0, 1.0) for b in (0.0, 2.0) for c in (-1.0, 1.0)}
    assert {tuple(row) for row in corners} == want


def test_box_corners_are_every_corner_once():
    """2^m rows, each a distinct corner (every coordinate at one of its two limits), for m = 1..5."""
    for m in range(1, 6):
        lo = -np.arange(1.0, m + 1)
        hi = 10.0 * np.arange(1.0, m + 1)
        corners = box_corners(lo, hi)
        assert corners.shape == (2**m, m)
        assert np.all((corners == lo) | (corners == hi))
        assert np.unique(corners, axis=0).shape[0] == 2**m
