"""ACAI, the available control authority index (:mod:`alloc.allocation.acai`): known answers on the cube and on
flat sets, the two conventions against qhull, Clarabel and Du et al.'s published algorithm, the tolerance at
the boundary, messages.

Tolerances are stated per test; ``size`` is ``ams.size`` (sum of generator lengths).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from acai_reference import du_published
from conftest import assert_message, identity_set, random_set
from numpy.testing import assert_allclose
from qp_reference import clarabel_wls

from alloc import AttainableMomentSet, uniform_directions
from alloc.allocation import acai
from alloc.allocation.acai import distance_to_set
from alloc.errors import FlatSetError, InputError, ShapeError


def test_acai_cube_known_answers():
    """Cube [-1,1]^3: 1 at the centre, 0.5 at (0.5,0,0), -1 at (2,0,0); (2,2,0): alloc -sqrt(2), du -1."""
    ams = identity_set([-1.0] * 3, [1.0] * 3)
    assert_allclose(acai(ams), 1.0, rtol=1e-15)
    assert_allclose(acai(ams, point=[0.5, 0, 0]), 0.5, rtol=1e-15)
    assert_allclose(acai(ams, point=[2, 0, 0]), -1.0, rtol=1e-12)
    assert_allclose(acai(ams, point=[2, 0, 0], convention="du"), -1.0, rtol=1e-15)
    assert_allclose(acai(ams, point=[2, 2, 0]), -np.sqrt(2), rtol=1e-12)
    assert_allclose(acai(ams, point=[2, 2, 0], convention="du"), -1.0, rtol=1e-15)
    with pytest.raises(InputError, match="convention must be one of alloc, du"):
        acai(ams, convention="quan")


@pytest.mark.parametrize("seed", range(4))
def test_acai_against_qhull_lp_and_du(seed):
    """Inside: min facet slack = distance to the qhull facets (independent H-rep), to 1e-10 size.
    Outside: -distance = -(least ||B u - p||) by Clarabel, to 1e-8 size.  'du' = Du et al.'s published algorithm."""
    from scipy.spatial import ConvexHull

    ams = random_set(3, 6, seed)
    corners = np.array(list(itertools.product(*zip(ams.u_min, ams.u_max)))) @ ams.B.T
    hull = ConvexHull(corners)
    rng = np.random.default_rng(seed)
    inside = ams.origin + 0.2 * rng.standard_normal((5, 3)) * ams.size / 6
    inside = inside[ams.contains(inside)]
    for p in inside:
        qh = float(np.min(-(hull.equations[:, :3] @ p + hull.equations[:, 3])))
        assert_allclose(acai(ams, point=p), qh, rtol=0, atol=1e-10 * ams.size)
        assert_allclose(acai(ams, point=p, convention="du"), qh, rtol=0, atol=1e-10 * ams.size)
    far = ams.centre + uniform_directions(5, 3, seed=seed) * ams.size
    for p in far:
        A = np.vstack([ams.B, np.zeros((0, ams.m))])
        u = clarabel_wls(A, p, ams.u_min, ams.u_max)
        dist = float(np.linalg.norm(ams.B @ u - p))
        assert_allclose(acai(ams, point=p), -dist, rtol=0, atol=1e-8 * ams.size)
        assert_allclose(
            acai(ams, point=p, convention="du"), du_published(ams.B, ams.u_min, ams.u_max, p), rtol=1e-12, atol=1e-14
        )
        assert acai(ams, point=p) <= acai(ams, point=p, convention="du") + 1e-12


def test_acai_flat_set():
    flat = AttainableMomentSet(np.array([[1.0, 2.0], [2.0, 4.0]]), -np.ones(2), np.ones(2))
    assert acai(flat) == 0.0
    assert_allclose(acai(flat, point=[0.0, 1.0]), -np.sqrt(0.2) * 1.0 * 1.0, rtol=1e-9)
    with pytest.raises(FlatSetError, match="convention 'du'"):
        acai(flat, convention="du")


def test_acai_messages():
    with pytest.raises(InputError) as info:
        acai([1.0])
    assert_message(info, "ams", "AttainableMomentSet", "list")
    with pytest.raises(ShapeError) as info:
        acai(identity_set([-1.0] * 3, [1.0] * 3), point=[0.0, 0.0])
    assert_message(info, "point", "length 2", "3")


def test_acai_just_outside_a_vertex_counts_within_the_tolerance():
    """Cube [-1, 1]^3 (size 3): the point (1 + 1e-9)(1, 1, 1) is 1e-9 beyond three facets, within
    ORIGIN_TOL * size = 3e-9, so the index is the slack -1e-9 (not minus the distance sqrt3 1e-9).
    1e-8 beyond is outside: minus the distance, -sqrt3 1e-8."""
    ams = identity_set([-1.0] * 3, [1.0] * 3)
    assert acai(ams, point=[1.0 + 1e-9] * 3) == pytest.approx(-1e-9, rel=1e-6)
    assert acai(ams, point=[1.0 + 1e-8] * 3) == pytest.approx(-np.sqrt(3.0) * 1e-8, rel=1e-6)
    assert acai(ams, point=[0.5, 0.0, 0.0]) == pytest.approx(0.5, rel=1e-15)


def test_acai_du_on_a_facet_is_plus_zero():
    """Du's index at a point on a face of the cube: s = 1 - |1| = 0 for that pair, min s = 0: +0.0."""
    value = acai(identity_set([-1.0] * 3, [1.0] * 3), point=[1.0, 0.0, 0.0], convention="du")
    assert value == 0.0 and not np.signbit(value)


def test_acai_flat_set_with_a_fixed_effector():
    """Rows 0 and 2 equal, effector 2 fixed at 0.5 (a zero range): the set is {(u_0 + 1, u_1, u_0 + 1)},
    u_0, u_1 in [-1, 1], i.e. x_0 = x_2 in [0, 2], |x_1| <= 1.  (3, 0, 3) is sqrt2 from (2, 0, 2); (3, 0, 4) is
    sqrt5 from (2, 0, 2)... by least squares: x_0 = x_2 = t, min (3 - t)^2 + (4 - t)^2 at t = 3.5 -> 2: sqrt(1 + 4).
    A point of the set (1, 0.5, 1) has index +0.0; one 1e-9 outside it (within ORIGIN_TOL * size = 2.4e-9) too."""
    ams = AttainableMomentSet(np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 0.0], [1.0, 0.0, 2.0]]), np.array([-1.0, -1.0, 0.5]),
                              np.array([1.0, 1.0, 0.5]), origin=[1.0, 0.0, 1.0])
    assert ams.is_flat
    assert acai(ams, point=[3.0, 0.0, 3.0]) == pytest.approx(-np.sqrt(2.0), rel=1e-12)
    assert acai(ams, point=[3.0, 0.0, 4.0]) == pytest.approx(-np.sqrt(5.0), rel=1e-12)
    assert distance_to_set(ams, [3, 0, 4]) == pytest.approx(np.sqrt(5.0), rel=1e-12)
    for p in ([1.0, 0.5, 1.0], [1.0, 1.0 + 1e-9, 1.0]):
        value = acai(ams, point=p)
        assert value == 0.0 and not np.signbit(value), (p, value)


def test_acai_every_effector_fixed():
    """Both ranges zero: the set is the single point (0.5, -0.25) (size 0): index +0.0 there, -1 one unit away."""
    ams = AttainableMomentSet(np.eye(2), np.array([0.5, -0.25]), np.array([0.5, -0.25]), origin=[0.5, -0.25])
    value = acai(ams)
    assert value == 0.0 and not np.signbit(value)
    assert acai(ams, point=[1.5, -0.25]) == -1.0
    assert distance_to_set(ams, [0.5, 1.75]) == 2.0
