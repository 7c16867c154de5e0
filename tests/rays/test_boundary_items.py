"""Named cases of boundary origins and extreme inputs, each with its exact answer.

* ``vertex-mixed-scales``: columns of size ~1e5 and ~1e-5, origin at the vertex
  ``B (-1, -1, -1)``, rays along ± each column (exact λ: 2 along +B_j, 0 along -B_j);
* ``edge-6x6``: a 6 x 6 set with the origin on an edge, ray along that edge (exact λ: 1);
* ``one-point``: B = 0 (every direction leaves at once, λ = 0);
* ``extreme-length``: |d| = 1e-200 and 1e300 for the paper's triangles;
* the verification harness with a reference that fails on some directions.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from alloc import AttainableMomentSet, direct_allocation, solve_rays
from alloc.rays import lp as lp_package
from alloc.rays.exact import exact_rays
from alloc.rays.lp import available_lp_methods
from alloc.rays.lp._backend import RawAnswer
from alloc.rays.lp.highs import HighsRaySolver
from alloc.rays.verify import verify

LP = list(available_lp_methods())
ALL = ["hrep", "triangles", "qhull", *LP]

MIXED = np.array([[1e5, 2e-5, 3e-5], [2e4, -1e-5, 4e-5], [-3e4, 5e-5, -1e-5]])


def _vertex_set() -> AttainableMomentSet:
    return AttainableMomentSet(MIXED, -np.ones(3), np.ones(3), origin=MIXED @ -np.ones(3))


@pytest.mark.parametrize("method", ALL)
def test_vertex_origin_with_mixed_column_scales(method):
    """Along +B_j every method reaches the opposite vertex (λ = 2: u_j goes from -1 to 1); along -B_j it leaves at once.
    lp:highs, scipy and cvxpy:HIGHS said 'infeasible' (or λ = 0 'optimal') here; the exact review solves them."""
    ams = _vertex_set()
    d = np.vstack([MIXED.T, -MIXED.T])
    res = solve_rays(ams, d, method=method)
    assert_array_equal(res.status, ["optimal"] * 6, err_msg=method)
    floor = 1e-12 * ams.size / np.linalg.norm(d, axis=1)  # the harness's rounding floor, in units of each |d|
    err = np.abs(res.scale - [2, 2, 2, 0, 0, 0])
    assert np.all(err <= np.maximum(1e-9 * 2, floor)), (method, res.scale)
    assert res.scale[0] == pytest.approx(2.0, rel=1e-9)  # the big column: far above its floor (1e-12 size / 1e5)


def test_direct_allocation_reaches_an_attainable_demand_from_the_vertex():
    """The demand 1.5 B_1 from the vertex is attainable (λ = 2/1.5 >= 1): lp:highs finds λ as the closed form does and
    its commands produce the demand to 1e-9 of the set's size (it scaled the demand back to the origin before: an
    error of 338,534.75)."""
    ams = _vertex_set()
    demand = 1.5 * MIXED[:, 0]
    for method in ("hrep", "lp:highs"):
        res = direct_allocation(ams, demand, solver=method)
        assert res.status[0] == "optimal"
        assert res.scale[0] == pytest.approx(2.0 / 1.5, rel=1e-9)
    res = direct_allocation(ams, demand, solver="lp:highs")
    assert_allclose(res.u[0] @ ams.B.T, ams.origin + demand, rtol=0, atol=1e-9 * ams.size)


def _edge_set() -> AttainableMomentSet:
    rng = np.random.default_rng(7)
    B = rng.integers(-9, 10, size=(6, 6)).astype(float) * np.ldexp(1.0, [12, -12, 8, -8, 0, 12])[None, :]
    B += np.diag(np.ldexp(64.0, [12, -12, 8, -8, 0, 12]))
    u0 = np.array([-1.0, -1.0, -1.0, -1.0, -1.0, 0.0])  # an edge of the parallelepiped, along column 5
    return AttainableMomentSet(B, -np.ones(6), np.ones(6), origin=B @ u0)


@pytest.mark.parametrize("method", ["hrep", "qhull", *LP])
def test_edge_origin_of_a_6x6_set(method):
    """From the middle of an edge (u_5 = 0) along it: λ = 1 (u_5 to its limit); back along it, λ = 1; off it outward, 0.
    The exact review holds for k = 6 too (C(6, 5) = 6 facet pairs)."""
    ams = _edge_set()
    B = ams.B
    d = np.vstack([B[:, 5], -B[:, 5], -B[:, 0]])
    ex = exact_rays(ams.B, ams.u_min, ams.u_max, ams.origin, ams.size)
    assert ex is not None and ex.near_boundary
    assert [ex.scale(row) for row in d] == [1.0, 1.0, 0.0]
    res = solve_rays(ams, d, method=method)
    assert_array_equal(res.status, ["optimal"] * 3, err_msg=method)
    assert_allclose(res.scale, [1.0, 1.0, 0.0], rtol=1e-9, atol=1e-12 * ams.size / np.linalg.norm(B[:, 0]), err_msg=method)


@pytest.mark.parametrize("method", LP)
def test_one_point_set_gives_lambda_zero(method):
    """B = 0 (and, second, no effector with a range): the set is one point, every direction leaves it, λ = 0 'optimal'
    with u in the box (Clarabel said check_failed: its t of 1.9e-17 missed a residual tolerance of 2e-315)."""
    for B, lo, hi, origin in ((np.zeros((3, 4)), -np.ones(4), np.ones(4), None),
                              (np.ones((3, 2)), np.ones(2), np.ones(2), [2.0, 2.0, 2.0])):
        ams = AttainableMomentSet(B, lo, hi, origin=origin)
        res = solve_rays(ams, np.vstack([np.eye(3), -np.eye(3)]), method=method)
        assert_array_equal(res.status, ["optimal"] * 6)
        assert_array_equal(res.scale, np.zeros(6))
        assert np.all((res.u >= lo) & (res.u <= hi))


@pytest.mark.parametrize("length", [1e-200, 1e-300, 1e300])
def test_triangles_with_extreme_direction_lengths(length):
    """λ(c d) = λ(d) / c for |d| = 1e-200, 1e-300 and 1e300 (triangles gave NaN: |d| under- or overflowed)."""
    ams = AttainableMomentSet(np.eye(3) + 0.1, -np.ones(3), np.ones(3))
    d = np.array([[1.0, 1.0, 1.0], [0.3, -2.0, 0.1], [0.0, 0.0, -1.0]])
    unit = solve_rays(ams, d, method="triangles").scale
    res = solve_rays(ams, d * length, method="triangles")
    assert_array_equal(res.status, ["optimal"] * 3)
    assert_allclose(res.scale * length, unit, rtol=1e-14)
    assert_allclose(unit, solve_rays(ams, d, method="hrep").scale, rtol=1e-12)


def test_verify_treats_a_failed_reference_as_unknown(monkeypatch):
    """Directions where the reference's own answer is not proved are unknown: no other method is blamed there,
    their maximum disagreement stays finite, and the reference's own failures still count against it."""
    real_run = HighsRaySolver._run
    calls = {"n": 0}

    def flaky(self, d_hat):
        calls["n"] += 1
        if calls["n"] % 3 == 0:
            return RawAnswer("kError", "injected failure")
        return real_run(self, d_hat)

    monkeypatch.setattr(HighsRaySolver, "_run", flaky)
    ams = AttainableMomentSet(np.array([[1.0, 0.0, 0.5, 0.2], [0.0, 1.0, -0.3, 0.4], [0.2, 0.1, 1.0, -0.5]]),
                              -np.ones(4), np.ones(4))
    rep = verify(ams, n_directions=30, methods=["hrep"], reference="lp:highs", repeats=1, single_calls=2)
    ref = rep.methods["lp:highs"]
    failed = np.flatnonzero(ref.status != "optimal")
    assert failed.size == 10
    hrep = rep.methods["hrep"]
    assert hrep.over_tol.size == 0 and np.isfinite(hrep.max_rel_err) and hrep.max_rel_err <= 1e-9
    assert_array_equal(hrep.unknown, failed)
    assert_array_equal(ref.over_tol, failed)  # the reference's own failures are reported
    assert {d["method"] for d in rep.disagreements()} == {"lp:highs"}


def test_lambda_zero_from_a_large_set_needs_a_leaving_certificate():
    """Past the exact limit (C(30, 2) = 435 subsets), origin on a facet: outward along the facet normal λ = 0 is
    certified (a face through the origin faces d); inward it is the far side, as hrep says."""
    rng = np.random.default_rng(11)
    B = rng.normal(size=(3, 30))
    inside = AttainableMomentSet(B, -np.ones(30), np.ones(30))
    n, b = inside.normals[0], inside.offsets[0]
    u0 = np.sign(n @ B)
    on_facet = AttainableMomentSet(B, -np.ones(30), np.ones(30), origin=B @ u0)
    assert exact_rays(B, on_facet.u_min, on_facet.u_max, on_facet.origin, on_facet.size) is None
    d = np.vstack([n, -n, n + 1e-3 * rng.normal(size=3)])
    ref = solve_rays(on_facet, d, method="hrep").scale
    assert ref[0] == 0.0 and ref[1] > 0.0 and b > 0.0
    for method in LP:
        res = solve_rays(on_facet, d, method=method)
        ok = res.status == "optimal"
        assert ok[0] and res.scale[0] == 0.0, (method, res.status, lp_package.LP_METHODS)
        assert_allclose(res.scale[ok], ref[ok], rtol=1e-9, atol=1e-12 * on_facet.size, err_msg=method)
