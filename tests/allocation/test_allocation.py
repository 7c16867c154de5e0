"""direct_allocation: geometric (no LP) against LP, attainable and unattainable demands, hard cases."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_set
from numpy.testing import assert_allclose, assert_array_equal

import alloc
from alloc import AttainableMomentSet, boundary_scale, direct_allocation, uniform_directions
from alloc.errors import InputError, ShapeError, UnknownMethodError

LP = [m for m in alloc.available_methods() if m not in ("hrep", "triangles", "qhull")]


def check_result(ams: AttainableMomentSet, demands: np.ndarray, res, *, atol: float) -> None:
    """u within limits, B u = origin + achieved, achieved = min(λ, 1) d (relative to the origin, as every allocator's)."""
    assert np.all(res.u >= ams.u_min) and np.all(res.u <= ams.u_max)
    assert_allclose(res.u @ ams.B.T, ams.origin + res.achieved, atol=atol)
    expected = demands * np.minimum(res.scale, 1.0)[:, None]
    assert_allclose(res.achieved, expected, atol=atol)
    assert np.max(res.residual) <= atol


@pytest.mark.parametrize("k,m", [(3, 5), (3, 8), (4, 9), (2, 4)])
def test_geometric_reproduces_attainable_and_clips_unattainable(k, m):
    ams = random_set(k, m, seed=20 + k + m)
    d = uniform_directions(400, k, seed=1)
    lam = boundary_scale(ams, d)
    factors = np.random.default_rng(2).uniform(0.05, 2.0, 400)
    demands = d * (lam * factors)[:, None]  # about half attainable
    res = direct_allocation(ams, demands)
    check_result(ams, demands, res, atol=1e-12 * ams.size)
    assert_allclose(res.scale, 1.0 / factors, rtol=1e-12)
    assert_allclose(res.attainable, factors <= 1.0)
    assert np.all(res.status == "optimal")


@pytest.mark.parametrize("method", LP)
def test_lp_allocation_matches_geometric(method):
    ams = random_set(3, 7, seed=31)
    d = uniform_directions(30, 3, seed=3)
    demands = d * np.random.default_rng(4).uniform(0.1, 3.0, 30)[:, None]
    geo = direct_allocation(ams, demands)
    lp = direct_allocation(ams, demands, solver=method)
    rtol = 1e-6 if "CLARABEL" in method.upper() else 1e-9
    assert_allclose(lp.scale, geo.scale, rtol=rtol)
    assert_allclose(lp.achieved, geo.achieved, rtol=rtol, atol=rtol * ams.size)
    check_result(ams, demands, lp, atol=1e-7 * ams.size)


def test_degenerate_allocation_is_exact(degenerate_set):
    """Coplanar, parallel, zero and near-parallel columns: the facet solve still reproduces every demand."""
    name, ams = degenerate_set
    d = uniform_directions(300, ams.k, seed=5)
    demands = d * (boundary_scale(ams, d) * np.random.default_rng(6).uniform(0.1, 1.5, 300))[:, None]
    res = direct_allocation(ams, demands)
    check_result(ams, demands, res, atol=1e-9 * ams.size)


def test_flat_set_allocation():
    """Rank-deficient B: demands in range(B) are met; demands leaving it get λ = 0 and u for the origin."""
    B = np.array([[1.0, 0, 1, 2], [0, 1, 1, -1], [1, 1, 2, 1]])
    ams = AttainableMomentSet(B, -np.ones(4), np.ones(4))
    demands = np.array([[1.0, 0.0, 1.0], [8.0, 0.0, 8.0], [0.0, 0.0, 1.0]])
    res = direct_allocation(ams, demands)
    assert_allclose(res.scale, [4.0, 0.5, 0.0], atol=1e-12)
    assert_allclose(res.achieved, [[1.0, 0.0, 1.0], [4.0, 0.0, 4.0], [0.0, 0.0, 0.0]], atol=1e-12)
    check_result(ams, demands, res, atol=1e-12)


def test_zero_demand_gives_the_origin():
    ams = random_set(3, 6, seed=8)
    res = direct_allocation(ams, [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    assert res.scale[0] == np.inf
    assert_allclose(res.u[0] @ ams.B.T, ams.origin, atol=1e-12)


def test_hover_point_of_one_sided_rotors():
    """Rotors in [0, 1] with the origin at hover: the hover commands come out of the origin allocation."""
    B = np.array([[1.0, 1.0, 1.0, 1.0], [1.0, -1.0, 1.0, -1.0], [1.0, 1.0, -1.0, -1.0]])
    ams = AttainableMomentSet(B, np.zeros(4), np.ones(4), origin=[2.0, 0.0, 0.0])
    res = direct_allocation(ams, [[0.0, 0.0, 0.0], [0.0, 4.0, 0.0]])
    assert_allclose(res.u[0] @ B.T, [2.0, 0.0, 0.0], atol=1e-14)
    assert res.scale[1] == pytest.approx(0.5, rel=1e-14)  # u = (1, 0, 1, 0): roll 2 at thrust 2
    assert_allclose(res.achieved[1], [0.0, 2.0, 0.0], atol=1e-14)  # relative to the origin (2, 0, 0)
    assert_allclose(res.u[1] @ B.T, [2.0, 2.0, 0.0], atol=1e-14)


def test_auto_is_geometric_where_the_facets_exist_and_lp_where_they_do_not(monkeypatch):
    """method='auto' (the default) gives the closed form's answer on a set with facets, and the LP's on one whose
    facets are over the memory limit (where 'hrep' is refused)."""
    from alloc.allocation.direct import resolve_direct_solver
    from alloc.errors import SetTooLargeError

    ams = random_set(3, 6, seed=4)
    demands = np.random.default_rng(1).normal(size=(20, 3)) * ams.size
    assert resolve_direct_solver(ams, "auto") == "hrep"
    auto, geo = direct_allocation(ams, demands), direct_allocation(ams, demands, solver="hrep")
    assert_allclose(auto.scale, geo.scale, rtol=0, atol=0)
    monkeypatch.setenv("ALLOC_FACET_MEMORY_LIMIT", "1")
    big = AttainableMomentSet(ams.B, ams.u_min, ams.u_max, origin=ams.origin)
    assert not big.facets_available and resolve_direct_solver(big, "auto") == "lp:highs"
    with pytest.raises(SetTooLargeError):
        direct_allocation(big, demands, solver="hrep")
    lp = direct_allocation(big, demands)
    assert_allclose(lp.scale, geo.scale, rtol=1e-9)


def test_the_former_solver_name_still_allocates_with_a_warning():
    """'geometric' was 'hrep' before the solvers took the ray methods' names: the same numbers, and a DeprecationWarning."""
    ams = random_set(3, 5, seed=1)
    demands = uniform_directions(20, 3, seed=2)
    with pytest.warns(DeprecationWarning, match="'geometric' is now called 'hrep'"):
        old = direct_allocation(ams, demands, solver="geometric")
    new = direct_allocation(ams, demands, solver="hrep")
    assert_array_equal(old.u, new.u) and assert_array_equal(old.scale, new.scale)


def test_allocation_errors():
    ams = random_set(3, 4, seed=0)
    with pytest.raises(UnknownMethodError, match=r"unknown direct-allocation solver 'pinv'; expected one of: auto, hrep, lp:highs"):
        direct_allocation(ams, [1.0, 0, 0], solver="pinv")
    with pytest.raises(TypeError, match="method"):  # method= is the allocator (allocate); the ray solver is solver=
        direct_allocation(ams, [1.0, 0, 0], method="hrep")
    with pytest.raises(ShapeError, match=r"demands must have shape \(n, 3\)"):
        direct_allocation(ams, [1.0, 0])
    with pytest.raises(InputError, match=r"ams must be an AttainableMomentSet"):
        direct_allocation("set", [1.0, 0, 0])
