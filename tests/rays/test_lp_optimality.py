"""Every LP answer is proved optimal: a wrong λ is never reported as optimal, whatever the solver said.

A proved answer is primal feasible in the scaled problem (residual plus bound
violation at most ``PRIMAL_RTOL t`` plus a few roundings for the solver's own
point, a few roundings for a vertex computed here) and the dual bound of its
multipliers is at most ``OPTIMALITY_RTOL t`` (plus rounding) above it.  The
cases: the reported origin 1e-10 inside a vertex (``lp:highs`` gave 3.6x the
exact λ), boundary origins, degenerate and flat sets, faked solver answers
(suboptimal, infeasible, without or with wrong duals) for every backend, and
the duals each backend hands over.
"""

from __future__ import annotations

from fractions import Fraction
from itertools import combinations

import numpy as np
import pytest
from conftest import DEGENERATE

import alloc
from alloc import AttainableMomentSet
from alloc.rays import solve_rays
from alloc.rays.lp import available_lp_methods, make_lp_solver
from alloc.rays.lp._backend import RawAnswer
from alloc.rays.lp._problem import OPTIMALITY_RTOL
from alloc.rays.lp._proof import scaled_dual_bound

AVAILABLE = available_lp_methods()
#: Each backend's own status for an optimal answer (what a faked answer carries).
OPTIMAL = {"lp:highs": "kOptimal", "lp:clarabel": "Solved", "cvxpy:HIGHS": "optimal", "cvxpy:CLARABEL": "optimal", "scipy": 0}


def exact_scale(ams: AttainableMomentSet, d: np.ndarray) -> float:
    """λ in exact rational arithmetic on the float data of a full-dimensional 3-D set (every facet pair)."""
    B = [[Fraction(float(x)) for x in row] for row in ams.B]
    lo = [Fraction(float(x)) for x in ams.u_min]
    hi = [Fraction(float(x)) for x in ams.u_max]
    o = [Fraction(float(x)) for x in ams.origin]
    df = [Fraction(float(x)) for x in d]
    cols = [[B[i][j] for i in range(3)] for j in range(ams.m)]
    best = None
    for a, b in combinations(range(ams.m), 2):
        p, q = cols[a], cols[b]
        n = [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]]
        for sign in (1, -1):
            nn = [sign * x for x in n]
            nd = sum(x * y for x, y in zip(nn, df))
            if nd <= 0:
                continue
            h = sum((v * hi[j] if v > 0 else v * lo[j]) for j, v in enumerate(sum(x * y for x, y in zip(nn, col)) for col in cols))
            lam = (h - sum(x * y for x, y in zip(nn, o))) / nd
            best = lam if best is None or lam < best else best
    assert best is not None
    return float(best)


def _near_vertex_set(seed: int, inside: float) -> AttainableMomentSet:
    """A 3 x 7 set whose origin is ``inside`` (in u) from a vertex: u_o = v (1 - inside), v a vertex's signs."""
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((3, 7))
    v = np.sign(rng.standard_normal(3) @ B)
    return AttainableMomentSet(B, -np.ones(7), np.ones(7), origin=B @ (v * (1.0 - inside)))


@pytest.mark.parametrize("inside", [1e-10, 1e-12])
@pytest.mark.parametrize("method", AVAILABLE)
def test_origin_just_inside_a_vertex(method: str, inside: float) -> None:
    """The reported case: origin 1e-10 (in u) inside a vertex of a 3 x 7 set, where lp:highs returned 3.6x the
    exact λ with status optimal.  Now every direction is proved and agrees with exact rational arithmetic on the
    same float data to 1e-9 relative plus 1e-14 of the set's size (the data's own rounding: origin = B u_o is
    known to about eps times the set's size, and λ here is 1e-10 of it)."""
    for seed in (0, 1, 2):
        ams = _near_vertex_set(seed, inside)
        d = alloc.uniform_directions(25 if method in ("lp:highs", "lp:clarabel", "scipy") else 8, 3, seed=seed)
        res = solve_rays(ams, d, method=method)
        assert np.all(res.status == "optimal"), (seed, res.status)
        exact = np.array([exact_scale(ams, row) for row in d])
        tol = 1e-9 * exact + 1e-14 * ams.size / np.linalg.norm(d, axis=1)
        np.testing.assert_array_less(np.abs(res.scale - exact), tol, err_msg=f"seed {seed}")
        assert np.min(exact) < 1e-8 * ams.size  # the case is what it says: some exits within 1e-8 of the size


def _cube_just_inside_vertex() -> tuple[AttainableMomentSet, np.ndarray, float]:
    """B = I, limits ±1, origin 1e-10 inside the vertex (1, 1, 1); d leaves through x = 1 at λ = 1e-10."""
    ams = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3), origin=np.full(3, 1.0 - 1e-10))
    d = np.array([1.0, 0.5, 0.25])
    return ams, d, float(Fraction(1) - Fraction(1.0 - 1e-10))  # the exact exit scale of the float data


@pytest.mark.parametrize("method", AVAILABLE)
def test_an_answer_feasible_only_within_tolerance_is_not_reported(method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A solver answer 1e-10 beyond a limit, on the wrong facet (y = 1, reached at 2e-10, dual bound 2e-10):
    feasible within any solver's tolerance, twice the exact λ.  The proof computes the vertex and reports 1e-10."""
    ams, d, exact = _cube_just_inside_vertex()
    solver = make_lp_solver(method, ams)
    lp = solver._scaled
    d_hat, s_d = lp.scale_direction(d)
    t_wrong = 2e-10 * s_d
    z_wrong = (ams.origin + t_wrong / s_d * d - lp.mid) / lp.half  # reaches o + 2e-10 d: z_x = 1 + 1e-10
    y_wrong = np.array([0.0, 1.0, 0.0])
    assert scaled_dual_bound(lp.G, lp.c, d_hat, y_wrong)[0] == pytest.approx(t_wrong, rel=1e-5)

    monkeypatch.setattr(solver, "_run", lambda dh: RawAnswer(OPTIMAL[method], "faked", z_wrong, t_wrong, y_wrong))
    sol = solver.solve(d)
    assert sol.status == "optimal", sol.message
    assert sol.scale == pytest.approx(exact, rel=1e-6)
    assert np.all(sol.u <= ams.u_max) and np.all(sol.u >= ams.u_min)


@pytest.mark.parametrize("method", AVAILABLE)
@pytest.mark.parametrize("duals", ["solver", "none", "random"])
def test_suboptimal_answer_is_rejected(method: str, duals: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A feasible answer at 0.9 λ (0.9 z reaches 0.9 λ d from an origin at the centre) is check_failed,
    "not proved optimal", with the solver's own duals, without duals and with random ones."""
    B = np.random.default_rng(10).normal(size=(3, 8))
    ams = AttainableMomentSet(B, -np.ones(8), np.ones(8))
    solver = make_lp_solver(method, ams)
    run = solver._run
    rng = np.random.default_rng(0)

    def suboptimal(d_hat):
        raw = run(d_hat)
        dual = {"solver": raw.dual, "none": None, "random": rng.standard_normal(3)}[duals]
        return RawAnswer(raw.status, raw.message, 0.9 * raw.z, 0.9 * raw.t, dual)

    monkeypatch.setattr(solver, "_run", suboptimal)
    for d in alloc.uniform_directions(5, 3, seed=2):
        sol = solver.solve(d)
        assert sol.status == "check_failed", (duals, sol.scale, sol.message)
        assert np.isnan(sol.scale) and np.all(np.isnan(sol.u))
        assert "not proved optimal" in sol.message


@pytest.mark.parametrize("method", AVAILABLE)
def test_every_backend_hands_over_its_duals(method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Clarabel's ``solution.z[:k]``, cvxpy's ``dual_value``, HiGHS's ``row_dual``, linprog's
    ``eqlin.marginals``: each bounds t, tightly (within OPTIMALITY_RTOL), whatever its sign convention."""
    B = np.random.default_rng(10).normal(size=(3, 8))
    ams = AttainableMomentSet(B, -np.ones(8), np.ones(8))
    solver = make_lp_solver(method, ams)
    lp = solver._scaled
    for d in alloc.uniform_directions(10, 3, seed=4):
        d_hat, _ = lp.scale_direction(d)
        raw = solver._run(d_hat)
        assert raw.dual is not None and raw.dual.shape == (3,), method
        bound, rounding = scaled_dual_bound(lp.G, lp.c, d_hat, raw.dual)
        assert raw.t <= bound * (1 + 1e-9) + rounding
        assert bound - raw.t <= 10 * OPTIMALITY_RTOL * raw.t + rounding, (method, bound, raw.t)


@pytest.mark.parametrize("method", AVAILABLE)
def test_upper_bound_brackets_the_answer(method: str) -> None:
    """LPSolution.upper_bound: scale <= upper_bound <= scale (1 + OPTIMALITY_RTOL) plus rounding."""
    B = np.random.default_rng(12).normal(size=(4, 9))
    ams = AttainableMomentSet(B, -np.ones(9), 2 * np.ones(9), origin=B @ np.full(9, 0.3))
    solver = make_lp_solver(method, ams)
    for d in alloc.uniform_directions(15, 4, seed=1) * 1e3:
        sol = solver.solve(d)
        assert sol.ok, sol.message
        floor = 1e-13 * ams.size / np.linalg.norm(d)
        assert sol.scale <= sol.upper_bound + floor
        assert sol.upper_bound <= sol.scale * (1 + OPTIMALITY_RTOL) + floor


@pytest.mark.parametrize("name", sorted(DEGENERATE))
@pytest.mark.parametrize("method", AVAILABLE)
def test_degenerate_sets(method: str, name: str) -> None:
    """Parallel, antiparallel, coplanar, zero and integer columns (dual-degenerate faces): every direction
    proved and equal to hrep to 1e-9, with the coordinate axes and (1, ..., 1) among the directions."""
    B = DEGENERATE[name]
    k, m = B.shape
    rng = np.random.default_rng(7)
    u_min, u_max = -rng.random(m) - 0.1, rng.random(m) + 0.1
    ams = AttainableMomentSet(B, u_min, u_max, origin=B @ (u_min + (u_max - u_min) * rng.uniform(0.3, 0.7, m)))
    n = 30 if method in ("lp:highs", "lp:clarabel", "scipy") else 6
    d = np.vstack([alloc.uniform_directions(n, k, seed=3), np.eye(k), -np.eye(k), np.ones((1, k))])
    res = solve_rays(ams, d, method=method)
    assert np.all(res.status == "optimal"), res.status
    # near-parallel-1e-9: the exit facet's normal is known to 1e-9 only; hrep and the LP differ there by ~1e-9
    rtol = 5e-9 if name == "near-parallel-1e-9" else 1e-9
    np.testing.assert_allclose(res.scale, alloc.boundary_scale(ams, d), rtol=rtol, atol=1e-13 * ams.size)


@pytest.mark.parametrize("method", AVAILABLE)
def test_origin_on_a_vertex_gives_zero_outward(method: str) -> None:
    """Origin exactly at a vertex (as rounded: possibly 1e-15 outside): λ = 0 for directions that leave, as hrep
    says, proved by the dual bound (not 'infeasible', not check_failed); directions into the set get their λ."""
    rng = np.random.default_rng(3)
    B = rng.standard_normal((3, 7))
    v = np.sign(rng.standard_normal(3) @ B)
    ams = AttainableMomentSet(B, -np.ones(7), np.ones(7), origin=B @ v)
    d = np.vstack([alloc.uniform_directions(20, 3, seed=9), -(B @ v)[None, :]])
    res = solve_rays(ams, d, method=method)
    assert np.all(res.status == "optimal"), res.status
    ref = alloc.boundary_scale(ams, d)
    np.testing.assert_allclose(res.scale, ref, rtol=1e-9, atol=1e-13 * ams.size)
    assert np.sum(ref == 0.0) >= 5 and res.scale[-1] > 0.5


@pytest.mark.parametrize("method", AVAILABLE)
def test_flat_set(method: str) -> None:
    """Rank 2 in R^3 with the origin 1e-12 of the size off the plane (inside the set's tolerance): directions
    that leave the plane give λ = 0 (proved by the plane's normal), directions in it the 2-D answer."""
    rng = np.random.default_rng(21)
    top = rng.standard_normal((2, 6))
    B = np.vstack([top, top[0] - 0.5 * top[1]])
    normal = np.array([1.0, -0.5, -1.0]) / np.linalg.norm([1.0, -0.5, -1.0])
    inner = rng.uniform(-0.3, 0.3, 6)
    ams = AttainableMomentSet(B, -np.ones(6), np.ones(6), origin=B @ inner + 1e-12 * normal)
    flat = AttainableMomentSet(top, -np.ones(6), np.ones(6), origin=top @ inner)
    d2 = alloc.uniform_directions(10, 2, seed=1)
    in_plane = np.column_stack([d2, d2[:, 0] - 0.5 * d2[:, 1]])
    leaving = alloc.uniform_directions(10, 3, seed=2)
    res = solve_rays(ams, np.vstack([in_plane, leaving]), method=method)
    assert np.all(res.status == "optimal"), res.status
    np.testing.assert_allclose(res.scale[:10], alloc.boundary_scale(flat, d2), rtol=1e-9)
    np.testing.assert_array_equal(res.scale[10:], 0.0)


@pytest.mark.parametrize("method", AVAILABLE)
def test_anisotropic_rows_that_hrep_calls_flat(method: str) -> None:
    """Rows scaled 1e-6, 1, 1e6: the set is full-dimensional (the equilibrated LP sees rows of unit size), and
    every LP method gives the exact λ to 1e-9, where hrep's rank tolerance (1e-10 of the largest singular value,
    here 1e-12 apart) calls the set flat and answers 0."""
    B = np.random.default_rng(10).normal(size=(3, 8)) * np.array([[1e-6], [1.0], [1e6]])
    ams = AttainableMomentSet(B, -np.ones(8), np.ones(8))
    d = alloc.uniform_directions(8, 3, seed=1)
    res = solve_rays(ams, d, method=method)
    assert np.all(res.status == "optimal"), res.status
    np.testing.assert_allclose(res.scale, [exact_scale(ams, row) for row in d], rtol=1e-9)
