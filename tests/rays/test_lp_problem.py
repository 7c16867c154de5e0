"""The ray LP's problem data and its post-solve check (``alloc.rays.lp._problem``): RayProblem's copies, shapes,
reference size and tolerances; check_solution's pass-through, noise clamp, inclusive tolerances and dual
certificate; dual_bound; a failed solution; as_direction.

Every backend's answer goes through this one check, so its tolerances are tested here directly, on a cube and
boxes whose answers and duals are written down by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_message

from alloc import AttainableMomentSet
from alloc.errors import ShapeError
from alloc.rays.lp._problem import (
    CHECK_RTOL,
    LAM_CLAMP,
    RayProblem,
    as_direction,
    check_solution,
    dual_bound,
    failed_solution,
)


def _cube_problem():
    """The cube |u| <= 1 (B = I, k = m = 3), origin 0: λ along (1, 0, 0) is 1 at u = (1, 0, 0)."""
    return RayProblem(AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3)))


class _FakeSet:
    """SetData with whatever shapes a test needs (RayProblem must check them itself)."""

    def __init__(self, B, u_min, u_max, origin, k=None, m=None):
        self.B, self.u_min, self.u_max, self.origin = B, u_min, u_max, origin
        self.k = np.shape(B)[0] if k is None else k
        self.m = np.shape(B)[1] if m is None else m


# ----------------------------------------------------------- RayProblem and its tolerances
def test_ray_problem_copies_to_read_only_float64():
    B = [[1, 0], [0, 2]]
    p = RayProblem(_FakeSet(B, [0, 0], [1, 1], [0, 0]))
    for arr in (p.B, p.u_min, p.u_max, p.origin):
        assert arr.dtype == np.float64 and not arr.flags.writeable
    assert p.B.flags.c_contiguous
    fortran = RayProblem(_FakeSet(np.asfortranarray(np.arange(6.0).reshape(2, 3)), np.zeros(3), np.ones(3), np.zeros(2)))
    assert fortran.B.flags.c_contiguous and np.array_equal(fortran.B, np.arange(6.0).reshape(2, 3))
    with pytest.raises(ValueError):
        p.B[0, 0] = 5.0


def test_ray_problem_shape_errors_say_what_was_expected():
    eye = np.eye(2)
    with pytest.raises(ShapeError) as info:
        RayProblem(_FakeSet(eye, np.zeros(3), np.ones(3), np.zeros(2), m=3))
    assert_message(info, "ams.B", "(2, 2)", "(k, m) = (2, 3)")
    with pytest.raises(ShapeError) as info:
        RayProblem(_FakeSet(eye, np.zeros(2), np.ones(3), np.zeros(2)))
    assert_message(info, "ams.u_min", "ams.u_max", "(2,) and (3,)", "expected (2,)")
    with pytest.raises(ShapeError) as info:
        RayProblem(_FakeSet(eye, np.zeros(2), np.ones(2), np.zeros(3)))
    assert_message(info, "ams.origin", "(3,)", "expected (2,)")
    with pytest.raises(ShapeError) as info:
        RayProblem(_FakeSet(np.zeros((0, 2)), np.zeros(2), np.ones(2), np.zeros(0)))
    assert_message(info, "k >= 1", "m >= 1", "k = 0, m = 2")
    one = RayProblem(_FakeSet([[2.0]], [0.0], [1.0], [0.5]))  # k = m = 1 is a valid problem
    assert one.k == 1 and one.m == 1 and one.scale_ref == 2.0


def test_ray_problem_reference_size_and_tolerances():
    """scale_ref = max(max|origin|, Σ_j max_i|B_ij| max(|u_min_j|, |u_max_j|), tiny); residual_tol = 1e-7 scale_ref;
    bound_tol = 1e-7 x the largest range, or 1e-7 max(1, max|u|) when every range is 0."""
    small = RayProblem(_FakeSet(1e-3 * np.eye(3), -np.ones(3), np.ones(3), np.zeros(3)))
    assert small.scale_ref == pytest.approx(3e-3, rel=1e-15) and small.residual_tol == pytest.approx(3e-10, rel=1e-15)
    far = RayProblem(_FakeSet(1e-3 * np.eye(3), -np.ones(3), np.ones(3), np.array([10.0, 0.0, 0.0])))
    assert far.scale_ref == 10.0
    assert RayProblem(_FakeSet(np.zeros((1, 1)), [0.0], [0.0], [0.0])).scale_ref == np.finfo(float).tiny
    half = RayProblem(_FakeSet(np.eye(2), np.zeros(2), [0.5, 0.25], np.zeros(2)))
    assert half.bound_tol == pytest.approx(CHECK_RTOL * 0.5, rel=1e-15)
    fixed = RayProblem(_FakeSet(np.eye(2), [2.0, -3.0], [2.0, -3.0], [2.0, -3.0]))
    assert fixed.bound_tol == pytest.approx(CHECK_RTOL * 3.0, rel=1e-15)
    tiny_fixed = RayProblem(_FakeSet(np.eye(2), [0.5, 0.25], [0.5, 0.25], [0.5, 0.25]))
    assert tiny_fixed.bound_tol == pytest.approx(CHECK_RTOL * 1.0, rel=1e-15)


def test_as_direction_returns_float64_and_checks_the_length():
    p = _cube_problem()
    d = as_direction(p, [1, 0, 0])
    assert d.dtype == np.float64
    with pytest.raises(ShapeError) as info:
        as_direction(p, [1.0, 0.0])
    assert_message(info, "direction", "(2,)", "expected (3,)")


# --------------------------------------------------------------------- check_solution
def test_a_failed_solution_carries_nan_answers_and_the_message():
    s = failed_solution(_cube_problem(), "infeasible", "HiGHS said so")
    assert s.status == "infeasible" and s.message == "HiGHS said so" and not s.ok
    assert math.isnan(s.scale) and s.u.shape == (3,) and s.u.dtype == np.float64 and np.all(np.isnan(s.u))
    assert s.residual == math.inf and s.bound_violation == math.inf


def test_check_solution_accepts_the_exact_answer_and_its_duals():
    """u = (1, 0, 0), λ = 1 along (1, 0, 0): residual 0, no violation; the duals y = (1, 0, 0) bound λ by
    (support of the box along y - y.origin) / (y.d) = 1, meeting λ."""
    p = _cube_problem()
    d = np.array([1.0, 0.0, 0.0])
    s = check_solution(p, d, np.array([1.0, 0.0, 0.0]), 1.0, "optimal", "ok", np.array([1.0, 0.0, 0.0]))
    assert s.ok and s.scale == 1.0 and s.residual == 0.0 and s.bound_violation == 0.0
    assert dual_bound(p, d, np.array([-2.0, 0.0, 0.0])) == 1.0  # any sign and size of the duals


def test_check_solution_tolerances_are_relative_to_the_set():
    """scale_ref of the cube is 3 (Σ_j max_i |B_ij| max |u_j|); residual tol 3e-7, bound tol 2e-7 (range 2).
    A residual of 2e-7 passes and 4e-7 fails; a bound violation of 1e-7 passes and 3e-7 fails; a λ that the
    duals bound 1e-6 higher is not proved optimal, 2e-7 higher is."""
    p = _cube_problem()
    assert p.scale_ref == 3.0 and p.residual_tol == pytest.approx(3 * CHECK_RTOL) and p.bound_tol == pytest.approx(2 * CHECK_RTOL)
    d = np.array([1.0, 0.0, 0.0])
    ok = check_solution(p, d, np.array([1.0, 2e-7, 0.0]), 1.0, "optimal", "")
    assert ok.ok and ok.residual == pytest.approx(2e-7)
    bad = check_solution(p, d, np.array([1.0, 4e-7, 0.0]), 1.0, "optimal", "")
    assert bad.status == "check_failed" and "residual" in bad.message and math.isnan(bad.scale)
    assert bad.residual == pytest.approx(4e-7)
    ok = check_solution(p, d, np.array([1.0 + 1e-7, 0.0, 0.0]), 1.0 + 1e-7, "optimal", "")
    assert ok.ok and ok.bound_violation == pytest.approx(1e-7)
    bad = check_solution(p, d, np.array([1.0 + 3e-7, 0.0, 0.0]), 1.0 + 3e-7, "optimal", "")
    assert bad.status == "check_failed" and "bound violation" in bad.message
    # duals y = (1, e, 0): support 1 + e, so they bound λ by 1 + e; the tolerance is 1e-7 x max(λ, scale_ref / max|d|) = 3e-7
    proved = check_solution(p, d, np.array([1.0, 0.0, 0.0]), 1.0, "optimal", "", np.array([1.0, 2e-7, 0.0]))
    assert proved.ok
    unproved = check_solution(p, d, np.array([1.0, 0.0, 0.0]), 1.0, "optimal", "", np.array([1.0, 1e-6, 0.0]))
    assert unproved.status == "check_failed" and "not proved optimal" in unproved.message


def test_check_solution_clamps_noise_below_zero():
    p = _cube_problem()
    d = np.array([1.0, 0.0, 0.0])
    noise = -0.5 * LAM_CLAMP * p.scale_ref
    s = check_solution(p, d, np.zeros(3), noise, "optimal", "")
    assert s.ok and s.scale == 0.0
    s = check_solution(p, d, -1e-3 * d, -1e-3, "optimal", "")
    assert s.status == "check_failed" and "< 0" in s.message


def test_check_solution_passes_failures_and_missing_answers_through():
    p = _cube_problem()
    d = np.array([1.0, 0.0, 0.0])
    s = check_solution(p, d, None, None, "infeasible", "primal infeasible")
    assert s.status == "infeasible" and s.message == "primal infeasible" and np.isnan(s.scale)
    s = check_solution(p, d, np.array([1.0, 0.0, 0.0]), None, "optimal", "Optimal")
    assert s.status == "check_failed" and s.message == "solver reported 'Optimal' but returned no solution"
    assert s.u.shape == (3,) and np.all(np.isnan(s.u))
    s = check_solution(p, d, np.array([1.0, 0.0]), 1.0, "optimal", "Optimal")
    assert s.status == "check_failed" and s.message == "solver returned u of shape (2,); expected (3,)"
    s = check_solution(p, d, [1, 0, 0], 1, "optimal", "Optimal")
    assert s.ok and s.message == "Optimal" and s.u.dtype == np.float64 and s.scale == 1.0


def test_check_solution_non_finite_answers_fail_with_infinite_measures():
    p = _cube_problem()
    d = np.array([1.0, 0.0, 0.0])
    with np.errstate(invalid="ignore"):  # inf x 0 in the residual
        s = check_solution(p, d, np.array([1.0, 0.0, 0.0]), math.inf, "optimal", "")
    assert s.status == "check_failed" and "solver returned lam = inf" in s.message
    s = check_solution(p, d, np.array([np.nan, 0.0, 0.0]), 1.0, "optimal", "")
    assert s.status == "check_failed" and s.residual == math.inf and s.bound_violation == math.inf


def test_check_solution_noise_clamp_is_relative_to_the_direction_length():
    """The clamp is |λ d| < 1e-9 scale_ref: with max|d| = 10 and scale_ref 3, λ down to -3e-10 is noise,
    -1e-9 is not; with max|d| = 1, -1e-9 is noise and exactly -3e-9 is not."""
    p = _cube_problem()
    d10 = np.array([10.0, 0.0, 0.0])
    assert check_solution(p, d10, np.zeros(3), -2e-10, "optimal", "").scale == 0.0
    assert check_solution(p, d10, np.zeros(3), -1e-9, "optimal", "").status == "check_failed"
    d1 = np.array([1.0, 0.0, 0.0])
    assert check_solution(p, d1, np.zeros(3), -1e-9, "optimal", "").scale == 0.0
    edge = -LAM_CLAMP * p.scale_ref / 1.0
    assert check_solution(p, d1, np.zeros(3), edge, "optimal", "").status == "check_failed"


def test_check_solution_tolerances_are_inclusive():
    """A residual or a bound violation exactly at its tolerance passes (the check is <=)."""
    p = _cube_problem()
    d = np.array([1.0, 0.0, 0.0])
    s = check_solution(p, d, np.array([1.0, p.residual_tol, 0.0]), 1.0, "optimal", "")
    assert s.ok and s.residual == p.residual_tol
    box = RayProblem(AttainableMomentSet(np.eye(3), -np.ones(3), np.zeros(3), origin=[-0.5, -0.5, -0.5]))
    bt = box.bound_tol
    s = check_solution(box, d, np.array([bt, -0.5, -0.5]), 0.5 + bt, "optimal", "")
    assert s.ok and s.bound_violation == bt


# --------------------------------------------------------------------- dual bounds
def test_dual_bound_with_an_off_centre_origin_and_negated_duals():
    """Box u in [0, 2]³ (B = I), origin (0.5, 1, 1): along (1, 0, 0) λ = 1.5.  The duals y = ±(2, 0, 0) prove
    λ <= (support - y.origin)/(y.d) = (2·1 + 2·1 - 1)/2 = 1.5 in either sign; y.d = 0 proves nothing (inf)."""
    p = RayProblem(AttainableMomentSet(np.eye(3), np.zeros(3), 2 * np.ones(3), origin=[0.5, 1.0, 1.0]))
    d = np.array([1.0, 0.0, 0.0])
    assert dual_bound(p, d, np.array([2.0, 0.0, 0.0])) == 1.5
    assert dual_bound(p, d, np.array([-2.0, 0.0, 0.0])) == 1.5
    assert dual_bound(p, d, [-2, 0, 0]) == 1.5
    assert dual_bound(p, d, np.array([0.0, 1.0, 0.0])) == math.inf


def test_optimality_tolerance_is_relative_to_the_direction_length():
    """d = (10, 0, 0) on the cube: λ = 0.1; duals (1, 1e-6, 0) bound λ by 0.1 + 1e-7.  The tolerance is
    1e-7 max(λ, scale_ref/max|d|) = 3e-8, so λ is not proved optimal, and the message gives the gap."""
    p = _cube_problem()
    d = np.array([10.0, 0.0, 0.0])
    s = check_solution(p, d, np.array([1.0, 0.0, 0.0]), 0.1, "optimal", "", np.array([1.0, 1e-6, 0.0]))
    assert s.status == "check_failed"
    assert "bound lam by 0.1000001, 1e-07 above lam = 0.1" in s.message
