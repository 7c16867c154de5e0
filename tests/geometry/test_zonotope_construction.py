"""Zonotope facets and vertices and AttainableMomentSet's construction at the edges: rank-deficient and flat sets, merged
parallel and coplanar generators, origin tolerances, the size; every expected number is derived by hand."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose

from alloc.errors import InputError, OriginOutsideError, SetTooLargeError
from alloc.geometry import AttainableMomentSet
from alloc.geometry import zonotope as zt
from alloc.geometry.zonotope import zonotope_volume
from alloc.rays import boundary_scale


def test_a_set_of_rank_one_is_a_segment_with_two_facets():
    """B = [[1, 2], [2, 4]], u in [-1, 1]: the segment from -(3, 6) to (3, 6) (both columns along (1, 2)/√5).

    In the reduced coordinate along q = ±(1, 2)/√5 the facets are ±q with offsets 3 √5 (= |q . g_1| + |q . g_2| =
    √5 + 2 √5), the signs of both generators ±1; in moment space they come with the equalities ±w, w ⊥ (1, 2).
    """
    ams = AttainableMomentSet(
        np.array([[1.0, 2.0], [2.0, 4.0]]), -np.ones(2), np.ones(2)
    )
    assert ams.rank == 1 and ams.is_flat
    reduced = ams.facets
    assert_allclose(np.abs(reduced.normals), [[1.0], [1.0]], rtol=0)
    assert reduced.normals[0, 0] == -reduced.normals[1, 0]
    assert_allclose(reduced.offsets, [3 * np.sqrt(5.0)] * 2, rtol=1e-15)
    assert np.array_equal(np.abs(reduced.signs), np.ones((2, 2), dtype=np.int8))
    assert reduced.signs.dtype == np.int8
    assert np.array_equal(reduced.signs[0], -reduced.signs[1])
    q = np.array([1.0, 2.0]) / np.sqrt(5.0)
    w = np.array([2.0, -1.0]) / np.sqrt(5.0)
    assert_allclose(np.abs(ams.normals @ q), [1.0, 1.0, 0.0, 0.0], atol=1e-15)
    assert_allclose(np.abs(ams.normals @ w), [0.0, 0.0, 1.0, 1.0], atol=1e-15)
    assert_allclose(ams.offsets, [3 * np.sqrt(5.0)] * 2 + [0.0, 0.0], rtol=1e-15)
    assert_allclose(
        boundary_scale(ams, [[1.0, 2.0], [-2.0, -4.0]], method="hrep"),
        [3.0, 1.5],
        rtol=1e-15,
    )
    # Directly: a 1-D zonotope centred at 0.5 with generators 1 and -2 (half-width 3), the zero one free.
    f = zt.zonotope_facets(np.array([[1.0, -2.0, 0.0]]), np.array([0.5]))
    assert f.normals.tolist() == [[1.0], [-1.0]]
    assert f.offsets.tolist() == [3.5, 2.5]
    assert f.signs.tolist() == [[1, -1, 0], [-1, 1, 0]]
    assert_allclose(
        zt.zonotope_vertices(np.array([[1.0, -2.0, 0.0]]), np.array([0.5])),
        [[-2.5], [3.5]],
        rtol=0,
    )


#: A fixed rotation with no axis-aligned rows, so facet normals from different subsets differ in their last bits.
Q, _ = np.linalg.qr(np.array([[1.0, 2.0, 3.0], [-2.0, 1.0, 0.5], [0.3, -1.0, 2.0]]))
#: Generators e1, e2, e1 + e2, e3 (limits ±1): a hexagonal prism, 8 facets and 12 vertices (coplanar columns).
HEX = np.array([[1.0, 0.0, 1.0, 0.0], [0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def test_coplanar_generators_merge_at_any_size_and_far_from_the_origin():
    """The rotated hexagonal prism has 8 facets and 12 vertices scaled by 1e-3, 1 and 1e3 (the merge key is the
    offset relative to the set's size), and also with its centre 1e6 away (size counts the centre).  Its support
    values: 1 along ±e3, 2 along ±e1 and ±e2, √2 along ±(e1 - e2)/√2 (rotated)."""
    for unit in (1e-3, 1.0, 1e3):
        ams = AttainableMomentSet(unit * Q @ HEX, -np.ones(4), np.ones(4))
        assert ams.n_facets == 8, unit
        assert np.asarray(ams.vertices).shape == (12, 3), unit
        assert_allclose(
            ams.volume, unit**3 * 8 * 3, rtol=1e-12
        )  # 2^3 Σ |det| = 8 (1 + 1 + 1)
    f = zt.zonotope_facets(Q @ HEX, np.full(3, 1e6))
    assert f.normals.shape == (8, 3)
    assert_allclose(
        np.sort(f.offsets - f.normals @ np.full(3, 1e6)),
        [1, 1, np.sqrt(2), np.sqrt(2), 2, 2, 2, 2],
        rtol=1e-9,
    )


def test_parallel_columns_merge_at_any_size():
    """A column 0.7 times another (limits ±1) adds no facet: the set is that of one generator 1.7 times as long,
    also scaled by 1e3 (the parallel test is relative to the product of the lengths)."""
    rng = np.random.default_rng(8)
    B = rng.standard_normal((3, 5))
    B[:, 4] = 0.7 * B[:, 0]
    merged = B[:, :4].copy()
    merged[:, 0] *= 1.7
    for unit in (1.0, 1e3):
        ams = AttainableMomentSet(unit * B, -np.ones(5), np.ones(5))
        assert (
            ams.n_facets
            == AttainableMomentSet(unit * merged, -np.ones(4), np.ones(4)).n_facets
            == 2 * 6
        ), unit


def test_the_generators_of_a_facet_are_free_even_when_nearly_parallel():
    """Columns 0 and 1 parallel to 1e-9: the facet pair they span (normal g_0 x g_1, known to ~7 digits only) has
    both generators free (sign 0), the others fixed at ±1."""
    rng = np.random.default_rng(3)
    B = rng.standard_normal((3, 6))
    B[:, 1] = B[:, 0] + 1e-9 * rng.standard_normal(3)
    f = zt.zonotope_facets(B, np.zeros(3))
    n = np.cross(B[:, 0], B[:, 1])
    n /= np.linalg.norm(n)
    pair = np.flatnonzero(np.abs(f.normals @ n) > 1 - 1e-6)
    assert pair.size == 2
    for i in pair:
        assert f.signs[i, 0] == 0 and f.signs[i, 1] == 0
        assert np.all(np.abs(f.signs[i, 2:]) == 1)


def test_generators_with_no_facet_normal_are_refused_with_the_reason():
    G = np.outer([1.0, 2.0, 3.0], [1.0, -2.0, 0.5])  # three parallel columns
    with pytest.raises(InputError) as info:
        zt.zonotope_facets(G, np.zeros(3))
    assert_message(info, "3 generators", "R^3", "facet normal", "numerically flat")


# --------------------------------------------------- AttainableMomentSet's build
def test_a_flat_sets_origin_tolerance_is_relative_to_its_size():
    """The plane z = 0 spanned by 1e3 e1 and 1e3 e2 (size 2e3, tolerance 1e-9 * 2e3 = 2e-6): an origin 1e-6 off the
    plane is on it, 3e-6 off is outside, with the distance in the message."""
    B = 1e3 * np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    ams = AttainableMomentSet(B, -np.ones(2), np.ones(2), origin=[0.0, 0.0, 1e-6])
    assert ams.rank == 2 and ams.size == 2e3
    with pytest.raises(OriginOutsideError) as info:
        AttainableMomentSet(B, -np.ones(2), np.ones(2), origin=[0.0, 0.0, 3e-6])
    assert_message(info, "origin", "outside", "3e-06", "affine hull", "rank 2 < 3", "u_min <= u <= u_max")


def test_past_the_memory_limit_a_plane_set_is_left_to_lp(monkeypatch):
    """k = 2, m = 4 (rank 2): up to 8 facets, 1520 bytes by the build estimate.  A limit of 1015 bytes refuses the
    build with the numbers (1.52e-06 GB over 1.02e-06 GB) and checks hover by an LP; a limit equal to the estimate
    allows it."""
    B = np.array([[1.0, 0.0, 1.0, -1.0], [0.0, 1.0, 1.0, 2.0]])
    assert zt.facet_build_estimate(2, 4) == (8, 1520)
    monkeypatch.setenv("ALLOC_FACET_MEMORY_LIMIT", "1015")
    ams = AttainableMomentSet(B, -np.ones(4), np.ones(4))
    assert not ams.facets_available
    for name in ("normals", "offsets", "n_facets", "facets"):
        with pytest.raises(SetTooLargeError) as info:
            getattr(ams, name)
        assert_message(info, "8 facets", "1.52e-06 GB", "1.02e-06 GB", "ALLOC_FACET_MEMORY_LIMIT", "method='lp:highs'",
                       "--method lp:highs")
    with pytest.raises(OriginOutsideError, match="a linear program finds no"):
        AttainableMomentSet(B, -np.ones(4), np.ones(4), origin=[5.0, 0.0])
    monkeypatch.setenv("ALLOC_FACET_MEMORY_LIMIT", "1520")
    ams = AttainableMomentSet(B, -np.ones(4), np.ones(4))
    assert ams.facets_available and ams.n_facets == 8


def test_a_point_set_has_empty_facets_and_every_equality():
    """No generator (u_min = u_max): rank 0, no facets (shapes (0, 0), (0,), (0, m) int8), normals ±e_i with
    offsets 0 (the equalities x = origin)."""
    ams = AttainableMomentSet(np.eye(3), np.ones(3), np.ones(3), origin=[1.0, 1.0, 1.0])
    f = ams.facets
    assert ams.rank == 0 and ams.n_facets == 0
    assert f.normals.shape == (0, 0) and f.offsets.shape == (0,)
    assert f.signs.shape == (0, 3) and f.signs.dtype == np.int8
    assert ams.normals.shape == (6, 3)
    assert_allclose(np.abs(ams.normals) @ np.ones(3), np.ones(6), rtol=1e-15)
    assert_allclose(np.abs(ams.normals).sum(axis=0), [2.0, 2.0, 2.0], rtol=1e-15)
    assert ams.offsets.tolist() == [0.0] * 6


def test_origin_outside_message_gives_the_facets_normal_to_four_decimals():
    """B = [[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]], limits ±1: the facet spanned by e1 and (1, 1, 1) has normal
    (0, -1, 1)/√2 and passes through (0, -1, 1); an origin 1e-6 beyond it is refused with that normal."""
    B = np.array([[1.0, 0, 0, 1], [0, 1.0, 0, 1], [0, 0, 1.0, 1]])
    origin = np.array([0.0, -1.0, 1.0]) + 1e-6 * np.array([0.0, -1.0, 1.0]) / np.sqrt(
        2.0
    )
    with pytest.raises(OriginOutsideError) as info:
        AttainableMomentSet(B, -np.ones(4), np.ones(4), origin=origin)
    assert_message(info, "origin", "outside", "1e-06", "facet", "u_min <= u <= u_max")
    assert re.search(r"\[.*-0\.7071 +0\.7071\]", str(info.value)), str(info.value)


def test_the_sets_size_by_hand():
    """size = max(Σ_j |g_j|, max |c|, 1e-300): 3 + √3 for B = [[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]] (limits
    ±1; row lengths would give 3 √2), 1e-3 times that scaled by 1e-3 (no floor of 1), 100.5 for B = I with u in
    [100, 101] (the centre counts), 1e-300 for the point 0."""
    B = np.array([[1.0, 0, 0, 1], [0, 1.0, 0, 1], [0, 0, 1.0, 1]])
    assert_allclose(
        AttainableMomentSet(B, -np.ones(4), np.ones(4)).size,
        3 + np.sqrt(3.0),
        rtol=1e-15,
    )
    assert_allclose(
        AttainableMomentSet(1e-3 * B, -np.ones(4), np.ones(4)).size,
        1e-3 * (3 + np.sqrt(3.0)),
        rtol=1e-15,
    )
    far = AttainableMomentSet(
        np.eye(3), np.full(3, 100.0), np.full(3, 101.0), origin=np.full(3, 100.5)
    )
    assert far.size == 100.5
    assert AttainableMomentSet(np.eye(3), np.zeros(3), np.zeros(3)).size == 1e-300
    assert (
        AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3)).facets.signs.dtype
        == np.int8
    )


# ------------------------------------------------------------------------------ volume
def test_volume_of_fewer_generators_than_dimensions_is_zero():
    assert zonotope_volume(np.ones((3, 2))) == 0.0


def test_volume_sums_every_block_of_subsets():
    """70 unit generators along the axes (24 along x, 23 along y, 23 along z) make the box of sides 48, 46, 46:
    volume 101,568.  There are C(70, 3) = 54,740 subsets, more than one block of 50,000."""
    G = np.zeros((3, 70))
    G[0, :24] = 1.0
    G[1, 24:47] = 1.0
    G[2, 47:] = 1.0
    assert zonotope_volume(G) == pytest.approx(48.0 * 46.0 * 46.0, rel=1e-12)
