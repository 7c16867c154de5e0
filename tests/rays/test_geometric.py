"""The geometric ray solvers (``hrep``, ``qhull``) on sets of every rank: a flat set judged per direction length,
a point, a segment, and a boundary origin that qhull's rounding puts a hair outside its facet."""

from __future__ import annotations

import math

import numpy as np
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet, boundary_scale
from alloc.geometry.hull import qhull_hrep
from alloc.rays.geometric import hrep_scale


def _plane_set():
    """A flat set: three generators in the plane spanned by (1, 1, 0)/√2 and (0, 0, 1), |u| <= 1, origin 0."""
    a = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    c = np.array([0.0, 0.0, 1.0])
    B = np.column_stack([a, c, a + c])
    return AttainableMomentSet(B, -np.ones(3), np.ones(3)), a, c


# ------------------------------------------------------------------------ flat sets
def test_flat_set_each_direction_is_judged_on_its_own_length():
    """In one batch: a long in-plane direction (length 1e8, so its projection carries ~1e-8 of rounding),
    a tiny direction leaving the plane (1e-8 along (1, -1, 0)/√2) and a unit in-plane one.  The in-plane
    rays reach the boundary (λ(1e8 a) = λ(a)/1e8 = 2e-8, λ(a) = 2), the leaving one gets λ = 0, facet -1."""
    ams, a, _ = _plane_set()
    off = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)
    d = np.array([1e8 * a, 1e-8 * off, a])
    scale, facet = hrep_scale(ams, d)
    assert_allclose(scale[[0, 2]], [2e-8, 2.0], rtol=1e-12)
    assert scale[1] == 0.0 and facet[1] == -1
    assert facet[0] >= 0 and facet[2] >= 0
    assert_allclose(boundary_scale(ams, d), scale, rtol=0, atol=0)


def test_a_point_set_has_zero_scale_and_no_facet():
    """Every u fixed (u_min = u_max): the set is the point B u = origin; λ = 0 and facet -1 (intp) everywhere."""
    B = np.random.default_rng(2).standard_normal((3, 4))
    u = np.array([0.1, -0.2, 0.3, 0.0])
    point = AttainableMomentSet(B, u, u, origin=B @ u)
    d = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 3.0]])
    scale, facet = hrep_scale(point, d)
    assert np.array_equal(scale, [0.0, 0.0])
    assert np.array_equal(facet, [-1, -1]) and facet.dtype == np.intp


def test_a_segment_set_reaches_its_ends():
    """Rank 1: one generator (1, 2, 2)/3 with |u| <= 3, origin 0: λ = 3 along ±g, 0 off the line."""
    g = np.array([[1.0], [2.0], [2.0]]) / 3.0
    seg = AttainableMomentSet(g, [-3.0], [3.0])
    scale, facet = hrep_scale(seg, np.array([g[:, 0], -g[:, 0], [1.0, 0.0, 0.0]]))
    assert_allclose(scale, [3.0, 3.0, 0.0], rtol=1e-14, atol=0)
    assert facet[2] == -1 and facet[0] >= 0 and facet[1] >= 0


# --------------------------------------------------------------------------- qhull
def test_qhull_snaps_a_boundary_origin_within_rounding_to_the_facet():
    """A set of size 1e7 with its origin inside a facet (generators 0 and 1 free at 0.3, -0.2; the others at the
    facet's signs): qhull's plane offset is +4.7e-10 (rounding, below 1e-13 x size), so λ along the facet's
    outward normal is exactly 0 as for hrep, and inward it matches hrep."""
    rng = np.random.default_rng(5)
    B = 1e6 * rng.standard_normal((3, 5))
    n = np.cross(B[:, 0], B[:, 1])
    n /= np.linalg.norm(n)
    u0 = np.sign(n @ B)
    u0[0], u0[1] = 0.3, -0.2
    ams = AttainableMomentSet(B, -np.ones(5), np.ones(5), origin=B @ u0)
    d = np.array([n, n + 0.1 * B[:, 0] / 1e6, -n])
    _, b = qhull_hrep(ams.B, ams.u_min, ams.u_max, ams.origin)
    assert 0.0 < np.min(np.abs(b)) < 1e-9  # the premise: a positive rounding offset
    q = boundary_scale(ams, d, method="qhull")
    assert q[0] == 0.0 and q[1] == 0.0 and boundary_scale(ams, d[:1])[0] == 0.0
    assert_allclose(q[2], boundary_scale(ams, d[2:])[0], rtol=1e-12)
