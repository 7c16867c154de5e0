"""direct_allocation: geometric (no LP) against LP, attainable and unattainable demands, hard cases, the origin's
commands (derived by hand), demands in blocks."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from conftest import assert_message, identity_set, random_set
from numpy.testing import assert_allclose, assert_array_equal

import alloc
import alloc.allocation.direct as direct_module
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


# ------------------------------------------------------------- the origin's commands, blocks, edge demands
def test_direct_lp_origin_inputs_between_the_plus_minus_e1_boundary_points():
    """B = [[1, 0, 1], [0, 1, 1]], box [-1, 1]^3, origin (0.5, 0).  Along +e_1 the boundary is reached at
    lambda = 1.5 by the unique vertex (1, -1, 1); along -e_1 at lambda = 2.5 by (-1, 1, -1).  The origin lies
    between them: u_o = (2.5 (1, -1, 1) + 1.5 (-1, 1, -1)) / 4 = (0.25, -0.25, 0.25)."""
    B = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    ams = AttainableMomentSet(B, -np.ones(3), np.ones(3), origin=[0.5, 0.0])
    res = direct_allocation(ams, [[0.0, 0.0], [3.0, 0.0]], solver="lp:highs")
    assert_allclose(res.u[0], [0.25, -0.25, 0.25], rtol=0, atol=1e-9)
    assert_allclose(res.u[1], [1.0, -1.0, 1.0], rtol=0, atol=1e-9)
    assert res.scale[1] == pytest.approx(0.5, rel=1e-9)


def test_direct_lp_origin_inputs_when_the_scales_sum_to_one():
    """Box [-0.5, 0.5]^2, B = I: +-e_1 reach the boundary at lambda = 0.5 each (sum 1); u_o = 0."""
    ams = identity_set([-0.5, -0.5], [0.5, 0.5])
    res = direct_allocation(ams, [[0.0, 0.0]], solver="lp:highs")
    assert_allclose(res.u, [[0.0, 0.0]], rtol=0, atol=1e-12)


def test_direct_lp_flat_set_with_e1_outside_the_span():
    """Channel 0 is never produced (row of zeros): +-e_1 both have lambda = 0 and the origin's commands are the
    LP's own; they still produce the origin (0, 0.5)."""
    ams = AttainableMomentSet(np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 1.0]]), -np.ones(3), np.ones(3), origin=[0.0, 0.5])
    res = direct_allocation(ams, [[0.0, 0.0]], solver="lp:highs")
    assert np.all(np.isfinite(res.u))
    assert_allclose(res.u @ ams.B.T, [[0.0, 0.5]], rtol=0, atol=1e-12)


class _FailingSolver:
    """An LP solver whose -e_1 solve fails (to reach the origin-allocation error)."""

    def __init__(self, real):
        self.real = real

    def solve(self, d):
        sol = self.real.solve(d)
        if d[0] < 0 and np.count_nonzero(d) == 1:
            return dataclasses.replace(sol, status="infeasible")
        return sol


def test_direct_lp_origin_failure_is_reported(monkeypatch):
    real = direct_module.lp.make_lp_solver
    monkeypatch.setattr(direct_module.lp, "make_lp_solver", lambda method, ams, warm_start=True: _FailingSolver(real(method, ams, warm_start=warm_start)))
    with pytest.raises(InputError) as info:
        direct_allocation(identity_set([-1.0] * 2, [1.0] * 2), [[0.5, 0.0]], solver="lp:highs")
    assert_message(info, "'lp:highs'", "origin", "optimal, infeasible")


def test_direct_geometric_origin_inputs_of_rank_one_and_rank_zero_sets():
    """Rank 1: B = [[1, 2, 0.5], [2, 4, 1]], origin (0.5, 1): zero demand produces the origin.
    Rank 0 (B = 0): zero demand gives the middle of the box, any other demand scale 0."""
    ams = AttainableMomentSet(np.array([[1.0, 2.0, 0.5], [2.0, 4.0, 1.0]]), -np.ones(3), np.ones(3), origin=[0.5, 1.0])
    res = direct_allocation(ams, [[0.0, 0.0]])
    assert_allclose(res.u @ ams.B.T, [[0.5, 1.0]], rtol=0, atol=1e-14)
    zero = AttainableMomentSet(np.zeros((2, 3)), -np.ones(3), np.array([1.0, 3.0, 1.0]))
    res = direct_allocation(zero, [[0.0, 0.0], [1.0, 0.0]])
    assert_array_equal(res.u, [[0.0, 1.0, 0.0]] * 2)
    assert_array_equal(res.scale, [np.inf, 0.0])


@pytest.mark.parametrize("method", ["hrep", "lp:highs"])
def test_direct_zero_and_tiny_demands_without_warnings(method):
    """Cube: a zero demand gives scale inf and u = 0; 1e-320 (subnormal) has lambda = 1/1e-320, beyond float64:
    inf, and u = 0 + (u_b - 0)/inf = 0.  No RuntimeWarning on the way; residual per demand, shape (n,)."""
    ams = identity_set([-1.0] * 3, [1.0] * 3)
    with warnings.catch_warnings(action="error"):
        res = direct_allocation(ams, [[0.0, 0.0, 0.0], [1e-320, 0.0, 0.0], [2.0, 0.0, 0.0]], solver=method)
    assert_array_equal(res.scale[:2], [np.inf, np.inf])
    assert res.scale[2] == pytest.approx(0.5, rel=1e-12)
    assert_allclose(res.u, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], rtol=0, atol=1e-12)
    assert res.residual.shape == (3,)
    assert list(res.outcome) == ["optimal", "optimal", "scaled"]


def test_direct_allocation_in_blocks_equals_one_block(monkeypatch):
    """Demands split into blocks of ALLOCATION_CHUNK give the same result as one call; exactly one block's worth
    is not split."""
    ams = identity_set([-1.0, -2.0, -1.0], [3.0, 2.0, 1.0])
    d = np.array([[8.0, 1.0, 0.0], [0.5, 0.5, 0.5], [0.0, 0.0, 0.0], [-4.0, 4.0, 1.0], [0.1, -0.2, 0.3], [1.0, 1.0, 1.0], [-1.0, 0.0, 0.0]])
    whole = direct_allocation(ams, d)
    whole_lp = direct_allocation(ams, d, solver="lp:highs")
    monkeypatch.setattr(direct_module, "ALLOCATION_CHUNK", 3)
    for rows in (slice(None), slice(0, 3)):
        parts = direct_allocation(ams, d[rows])
        parts_lp = direct_allocation(ams, d[rows], solver="lp:highs")
        for field in ("u", "scale", "achieved", "status", "residual"):
            assert_array_equal(getattr(parts, field), getattr(whole, field)[rows], err_msg=field)
            assert_array_equal(getattr(parts_lp, field), getattr(whole_lp, field)[rows], err_msg=field)
    assert_allclose(whole.u[0], [3.0, 3.0 / 8.0, 0.0], rtol=1e-15)  # lambda = 3/8 along (8, 1, 0)


def test_direct_allocation_names_the_wrong_set_type():
    with pytest.raises(InputError) as info:
        direct_allocation("set", [1.0, 0.0])
    assert_message(info, "ams", "AttainableMomentSet", "str")
