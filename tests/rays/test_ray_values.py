"""Values and contracts of the ray solvers that mutation testing found unguarded.

Each test proves a value or a documented rule; the mutants each one kills are
listed in tools/mutation.md.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import pytest
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet, boundary_scale, solve_rays
from alloc.rays.geometric import hrep_scale
from alloc.rays.lp._packages import importable
from alloc.rays.lp._problem import CHECK_RTOL, LAM_CLAMP, RayProblem, check_solution, dual_bound, failed_solution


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
    from alloc.geometry.hull import qhull_hrep

    _, b = qhull_hrep(ams.B, ams.u_min, ams.u_max, ams.origin)
    assert 0.0 < np.min(np.abs(b)) < 1e-9  # the premise: a positive rounding offset
    q = boundary_scale(ams, d, method="qhull")
    assert q[0] == 0.0 and q[1] == 0.0 and boundary_scale(ams, d[:1])[0] == 0.0
    assert_allclose(q[2], boundary_scale(ams, d[2:])[0], rtol=1e-12)


# ------------------------------------------------------------------------ solve_rays
def test_solve_rays_defaults_to_hrep():
    cube = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    res = solve_rays(cube, [[1.0, 1.0, 1.0]])
    assert res.method == "hrep"
    assert res.scale[0] == pytest.approx(1.0, rel=1e-15) and res.status[0] == "optimal"


# ----------------------------------------------------------------- LP post-solve check
def _cube_problem():
    """The cube |u| <= 1 (B = I, k = m = 3), origin 0: λ along (1, 0, 0) is 1 at u = (1, 0, 0)."""
    return RayProblem(AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3)))


def test_a_failed_solution_carries_nan_answers_and_the_message():
    s = failed_solution(_cube_problem(), "infeasible", "HiGHS said so")
    assert s.status == "infeasible" and s.message == "HiGHS said so" and not s.ok
    assert math.isnan(s.scale) and s.u.shape == (3,) and s.u.dtype == np.float64 and np.all(np.isnan(s.u))
    assert s.residual == math.inf and s.bound_violation == math.inf


def test_importable_says_yes_for_an_installed_module():
    assert importable("numpy") is True
    assert importable("no_such_module_here") is False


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


def test_geometric_answers_are_optimal_and_a_non_finite_one_is_failed(monkeypatch):
    """solve_rays: every finite geometric λ has status "optimal"; a method that returns inf or NaN for a
    direction gets status "failed" and λ NaN there (the contract of RayResult)."""
    from dataclasses import replace

    import alloc.rays.solve as solve_module

    cube = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    res = solve_rays(cube, [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]], method="hrep")
    assert res.status.tolist() == ["optimal", "optimal"] and res.status.dtype.kind == "U"
    assert_allclose(res.scale, [1.0, 0.5], rtol=1e-15)
    record = solve_module.get_method("hrep")
    broken = replace(record, scale=lambda ams, d: np.array([1.0, np.inf, np.nan]))
    monkeypatch.setattr(solve_module, "get_method", lambda name: broken)
    res = solve_rays(cube, np.eye(3), method="hrep")
    assert res.status.tolist() == ["optimal", "failed", "failed"]
    assert res.scale[0] == 1.0 and np.isnan(res.scale[1]) and np.isnan(res.scale[2])


# ----------------------------------------------------------- RayProblem and its tolerances
class _FakeSet:
    """SetData with whatever shapes a test needs (RayProblem must check them itself)."""

    def __init__(self, B, u_min, u_max, origin, k=None, m=None):
        self.B, self.u_min, self.u_max, self.origin = B, u_min, u_max, origin
        self.k = np.shape(B)[0] if k is None else k
        self.m = np.shape(B)[1] if m is None else m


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
    from alloc.errors import ShapeError

    eye = np.eye(2)
    with pytest.raises(ShapeError, match=r"^ams.B has shape \(2, 2\); expected \(k, m\) = \(2, 3\)$"):
        RayProblem(_FakeSet(eye, np.zeros(3), np.ones(3), np.zeros(2), m=3))
    with pytest.raises(ShapeError, match=r"^ams.u_min and ams.u_max have shapes \(2,\) and \(3,\); expected \(2,\)$"):
        RayProblem(_FakeSet(eye, np.zeros(2), np.ones(3), np.zeros(2)))
    with pytest.raises(ShapeError, match=r"^ams.origin has shape \(3,\); expected \(2,\)$"):
        RayProblem(_FakeSet(eye, np.zeros(2), np.ones(2), np.zeros(3)))
    with pytest.raises(ShapeError, match=r"^the set needs k >= 1 rows and m >= 1 effectors; got k = 0, m = 2$"):
        RayProblem(_FakeSet(np.zeros((0, 2)), np.zeros(2), np.ones(2), np.zeros(0)))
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


# --------------------------------------------------------------------- check_solution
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


# ------------------------------------------------------------------------- packages
def test_missing_package_messages_name_what_to_install():
    from alloc.errors import SolverUnavailableError
    from alloc.rays.lp._packages import require_package

    with pytest.raises(SolverUnavailableError) as err:
        require_package("no_such_module_xyz", "lp:x")
    assert str(err.value) == ("method 'lp:x' needs the package no_such_module_xyz: pip install no_such_module_xyz"
                              " (or every optional solver: pip install 'alloc[solvers]')")
    with pytest.raises(SolverUnavailableError) as err:
        require_package("no_such_module_xyz", "lp:highs", "highspy")
    assert str(err.value) == "method 'lp:highs' needs the package highspy: pip install highspy"


def test_as_direction_returns_float64_and_checks_the_length():
    from alloc.errors import ShapeError
    from alloc.rays.lp._problem import as_direction

    p = _cube_problem()
    d = as_direction(p, [1, 0, 0])
    assert d.dtype == np.float64
    with pytest.raises(ShapeError, match=r"^direction has shape \(2,\); expected \(3,\)$"):
        as_direction(p, [1.0, 0.0])


def test_backend_defaults_and_its_one_solve_path():
    """A backend warm-starts by default, names its pip package when missing, maps an unknown solver status to
    "failed" and keeps the solver's message."""
    from alloc.errors import SolverUnavailableError
    from alloc.rays.lp._backend import LPRayBackend, RawAnswer

    class Echo(LPRayBackend):
        method, package = "lp:echo", "numpy"
        STATUS_MAP: ClassVar[dict[object, str]] = {"done": "optimal"}

        def _build(self, module, problem):
            self.answers = []

        def _run(self, d):
            return self.answers.pop(0)

    cube = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    echo = Echo(cube)
    assert echo.warm_start is True and Echo(cube, warm_start=False).warm_start is False
    echo.answers = [RawAnswer("strange", "solver said strange"), RawAnswer("done", "fine", np.array([1.0, 0, 0]), 1.0)]
    s = echo.solve(np.array([1.0, 0.0, 0.0]))
    assert s.status == "failed" and s.message == "solver said strange"
    s = echo.solve(np.array([1.0, 0.0, 0.0]))
    assert s.ok and s.message == "fine" and s.scale == 1.0

    class Missing(Echo):
        method, package, pip_name = "lp:missing", "no_such_module_xyz", "no-such-dist"

    with pytest.raises(SolverUnavailableError, match=r"needs the package no-such-dist: pip install no-such-dist"):
        Missing(cube)


def test_quiet_highs_turns_output_off_and_restores_stdout_and_stderr(capfd):
    highspy = pytest.importorskip("highspy")
    from alloc.rays.lp._packages import quiet_highs

    h = quiet_highs(highspy)
    flag = h.getOptionValue("output_flag")
    assert (flag[1] if isinstance(flag, tuple) else flag) is False  # highspy returns (status, value) or the value
    import os

    os.write(1, b"stdout after\n")
    os.write(2, b"stderr after\n")
    out, err = capfd.readouterr()
    assert "stdout after" in out and "stderr after" in err
