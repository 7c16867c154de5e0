"""Tests of the LP ray backends in alloc.rays.lp."""

from __future__ import annotations

import sys
import types
from typing import ClassVar

import numpy as np
import pytest

from alloc import AttainableMomentSet
from alloc.errors import SolverUnavailableError, UnknownMethodError
from alloc.rays.lp import LP_METHODS, LPSolution, available_lp_methods, make_lp_solver
from alloc.rays.lp._backend import LPRayBackend, RawAnswer
from alloc.rays.lp._problem import RayProblem, check_solution

AVAILABLE = available_lp_methods()
HIGHS_BASED = [m for m in ("lp:highs", "cvxpy:HIGHS", "scipy") if m in AVAILABLE]
CLARABEL_BASED = [m for m in ("lp:clarabel", "cvxpy:CLARABEL") if m in AVAILABLE]


def rtol_of(method: str) -> float:
    return 1e-9  # every LP answer is proved (duals or the exact vertex), interior point or not


def make_set(B, u_min, u_max, origin) -> types.SimpleNamespace:
    B = np.asarray(B, dtype=float)
    return types.SimpleNamespace(
        B=B,
        u_min=np.asarray(u_min, dtype=float),
        u_max=np.asarray(u_max, dtype=float),
        origin=np.asarray(origin, dtype=float),
        k=B.shape[0],
        m=B.shape[1],
    )


def random_set(k: int, m: int, seed: int) -> types.SimpleNamespace:
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(k, m))
    u_min = -rng.random(m)
    u_max = rng.random(m) + 0.1
    inner = u_min + (u_max - u_min) * rng.uniform(0.2, 0.8, size=m)
    return make_set(B, u_min, u_max, B @ inner)


def random_directions(k: int, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, k))


def assert_feasible(ams, d: np.ndarray, sol: LPSolution, atol: float = 1e-8) -> None:
    assert sol.status == "optimal", sol.message
    assert np.all(np.isfinite(sol.u))
    np.testing.assert_allclose(ams.B @ sol.u, ams.origin + sol.scale * d, rtol=0, atol=atol)
    assert np.all(sol.u >= ams.u_min - atol) and np.all(sol.u <= ams.u_max + atol)
    assert sol.scale >= 0.0


@pytest.fixture(scope="module")
def solvers_cache() -> dict:
    return {}


def get_solver(cache: dict, method: str, ams, key: str):
    if (method, key) not in cache:
        cache[(method, key)] = make_lp_solver(method, ams)
    return cache[(method, key)]


def test_registry_names() -> None:
    assert LP_METHODS == ("lp:highs", "lp:clarabel", "cvxpy:HIGHS", "cvxpy:CLARABEL", "scipy")
    assert set(AVAILABLE) <= set(LP_METHODS)
    assert "lp:highs" in AVAILABLE and "scipy" in AVAILABLE


@pytest.mark.parametrize("method", AVAILABLE)
def test_known_answer_cube(method: str) -> None:
    ams = make_set(np.eye(3), -np.ones(3), np.ones(3), np.zeros(3))
    solver = make_lp_solver(method, ams)
    assert solver.method == method
    sol = solver.solve(np.ones(3) / np.sqrt(3.0))
    assert sol.status == "optimal", sol.message
    np.testing.assert_allclose(sol.scale, np.sqrt(3.0), rtol=rtol_of(method))
    np.testing.assert_allclose(sol.u, np.ones(3), atol=1e-6)
    sol = solver.solve(np.array([1.0, 0.0, 0.0]))
    assert sol.status == "optimal", sol.message
    np.testing.assert_allclose(sol.scale, 1.0, rtol=rtol_of(method))
    assert sol.residual <= 1e-9 and sol.bound_violation <= 1e-9


@pytest.mark.parametrize("method", AVAILABLE)
def test_one_sided_rotor_pair(method: str) -> None:
    ams = make_set([[1.0, 1.0], [1.0, -1.0]], [0.0, 0.0], [1.0, 1.0], [1.0, 0.0])
    solver = make_lp_solver(method, ams)
    for d in ([1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]):
        d = np.array(d)
        sol = solver.solve(d)
        np.testing.assert_allclose(sol.scale, 1.0, rtol=rtol_of(method))
        assert_feasible(ams, d, sol)


@pytest.mark.parametrize("shape", [(3, 8), (4, 12)])
def test_backends_agree(shape: tuple[int, int], solvers_cache: dict) -> None:
    k, m = shape
    ams = random_set(k, m, seed=k * 100 + m)
    dirs = random_directions(k, 50, seed=7 + k)
    scales = {}
    for method in AVAILABLE:
        solver = get_solver(solvers_cache, method, ams, f"agree{shape}")
        out = []
        for d in dirs:
            sol = solver.solve(d)
            assert_feasible(ams, d, sol)
            out.append(sol.scale)
        scales[method] = np.array(out)
    ref = scales["lp:highs"]
    assert np.all(ref > 0)
    for method in HIGHS_BASED:
        np.testing.assert_allclose(scales[method], ref, rtol=1e-9, err_msg=method)
    for method in CLARABEL_BASED:
        np.testing.assert_allclose(scales[method], ref, rtol=1e-9, err_msg=method)


@pytest.mark.parametrize("method", AVAILABLE)
def test_rank_deficient(method: str) -> None:
    rng = np.random.default_rng(3)
    top = rng.normal(size=(2, 6))
    B = np.vstack([top, top[0] + top[1]])
    u_min, u_max = -np.ones(6), np.ones(6)
    origin = B @ rng.uniform(-0.3, 0.3, size=6)
    ams = make_set(B, u_min, u_max, origin)
    solver = make_lp_solver(method, ams)
    # (1, 1, -1) is orthogonal to range(B) = {y : y3 = y1 + y2}, so it leaves the set at once.
    out = solver.solve(np.array([1.0, 1.0, -1.0]))
    assert out.status == "optimal", out.message
    assert abs(out.scale) <= 1e-8
    # A direction inside the range: compare with the 2-D problem on the first two rows.
    d2 = np.array([0.6, -0.8])
    d = np.array([d2[0], d2[1], d2[0] + d2[1]])
    flat = make_set(top, u_min, u_max, origin[:2])
    expected = make_lp_solver("scipy", flat).solve(d2).scale
    sol = solver.solve(d)
    assert expected > 0
    np.testing.assert_allclose(sol.scale, expected, rtol=rtol_of(method))
    assert_feasible(ams, d, sol)


def test_highs_cold_equals_warm() -> None:
    ams = random_set(3, 8, seed=11)
    warm = make_lp_solver("lp:highs", ams, warm_start=True)
    cold = make_lp_solver("lp:highs", ams, warm_start=False)
    assert warm.warm_start and not cold.warm_start
    for d in random_directions(3, 100, seed=12):
        a, b = warm.solve(d), cold.solve(d)
        assert a.status == b.status == "optimal"
        np.testing.assert_allclose(a.scale, b.scale, rtol=1e-12, atol=0)


def test_check_catches_wrong_u() -> None:
    ams = make_set(np.eye(3), -np.ones(3), np.ones(3), np.zeros(3))
    problem = RayProblem(ams)
    d = np.array([1.0, 0.0, 0.0])
    good = check_solution(problem, d, np.array([1.0, 0.0, 0.0]), 1.0, "optimal", "Optimal")
    assert good.status == "optimal" and good.scale == 1.0
    wrong = check_solution(problem, d, np.array([1.0, 1e-3, 0.0]), 1.0, "optimal", "Optimal")
    assert wrong.status == "check_failed"
    assert np.isnan(wrong.scale) and np.all(np.isnan(wrong.u))
    assert wrong.residual == pytest.approx(1e-3)
    assert "residual" in wrong.message
    outside = check_solution(problem, 1.2 * d, np.array([1.2, 0.0, 0.0]), 1.0, "optimal", "Optimal")
    assert outside.status == "check_failed" and np.isnan(outside.scale)
    assert outside.bound_violation == pytest.approx(0.2)
    # tiny negative lam is clamped; a non-optimal status never carries a number
    clamped = check_solution(problem, d, np.zeros(3), -1e-12, "optimal", "Optimal")
    assert clamped.status == "optimal" and clamped.scale == 0.0
    failed = check_solution(problem, d, np.zeros(3), 0.5, "failed", "Numerical error")
    assert failed.status == "failed" and np.isnan(failed.scale)
    assert failed.residual == np.inf and failed.bound_violation == np.inf


@pytest.mark.parametrize("method", available_lp_methods())
def test_check_in_backend(method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every backend goes through the one solve path: a solver answer with a wrong u is check_failed."""
    ams = make_set(np.eye(3), -np.ones(3), np.ones(3), np.zeros(3))
    solver = make_lp_solver(method, ams)
    run = solver._run

    def corrupt(d):
        raw = run(d)
        return type(raw)(raw.status, raw.message, raw.z + 1e-3, raw.t, raw.dual)

    monkeypatch.setattr(solver, "_run", corrupt)
    sol = solver.solve(np.array([1.0, 0.0, 0.0]))
    assert sol.status == "check_failed" and np.isnan(sol.scale)
    assert "post-solve check failed" in sol.message


def test_unknown_method() -> None:
    ams = make_set(np.eye(2), -np.ones(2), np.ones(2), np.zeros(2))
    with pytest.raises(UnknownMethodError, match="lp:highs"):
        make_lp_solver("lp:nope", ams)
    with pytest.raises(ValueError, match="cvxpy:CLARABEL"):
        make_lp_solver("lp:nope", ams)


@pytest.mark.parametrize(
    ("module", "method", "pip_name"),
    [
        ("clarabel", "lp:clarabel", "clarabel"),
        ("highspy", "lp:highs", "highspy"),
        ("cvxpy", "cvxpy:HIGHS", "cvxpy"),
    ],
)
def test_missing_package(monkeypatch: pytest.MonkeyPatch, module: str, method: str, pip_name: str) -> None:
    ams = make_set(np.eye(2), -np.ones(2), np.ones(2), np.zeros(2))
    monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(SolverUnavailableError, match=f"pip install {pip_name}"):
        make_lp_solver(method, ams)
    with pytest.raises(ImportError, match=repr(method)):
        make_lp_solver(method, ams)
    assert method not in available_lp_methods()


def test_optimality_certificate_rejects_a_feasible_but_suboptimal_answer() -> None:
    """A feasible (u, λ) below the optimum is not 'optimal' once the duals are checked; the optimum passes."""
    from alloc.rays.lp._problem import dual_bound

    ams = make_set(np.eye(3), -np.ones(3), np.ones(3), np.zeros(3))
    problem = RayProblem(ams)
    d = np.array([1.0, 0.0, 0.0])
    y = np.array([-2.0, 0.0, 0.0])  # any sign and scale of the multipliers
    assert dual_bound(problem, d, y) == pytest.approx(1.0, rel=1e-15)
    short = check_solution(problem, d, np.array([0.5, 0.0, 0.0]), 0.5, "optimal", "Optimal", y)
    assert short.status == "check_failed" and "not proved optimal" in short.message and np.isnan(short.scale)
    full = check_solution(problem, d, np.array([1.0, 0.0, 0.0]), 1.0, "optimal", "Optimal", y)
    assert full.status == "optimal" and full.scale == 1.0
    # multipliers orthogonal to d prove nothing: no false certificate
    assert dual_bound(problem, d, np.array([0.0, 1.0, 0.0])) == np.inf


@pytest.mark.parametrize("method", available_lp_methods())
def test_huge_direction_gives_the_exact_scale(method: str) -> None:
    """A direction of length 1e8 (the scipy backend once solved it unnormalised and reported 1.671 for 2.3175)."""
    from alloc import boundary_scale

    B = np.random.default_rng(10).normal(size=(3, 8))
    ams = AttainableMomentSet(B, -np.ones(8), np.ones(8))
    d = np.array([-0.99672, -1.05242, -0.11729])
    for scale in (1.0, 1e8, 1e-8):
        lam = boundary_scale(ams, d * scale, method=method)
        np.testing.assert_allclose(lam * scale, boundary_scale(ams, d)[0], rtol=1e-9,
                                   err_msg=f"{method} at |d| x {scale:g}")


@pytest.mark.parametrize("method", ["lp:highs", "scipy"])
def test_highs_backends_pass_their_duals_to_the_check(method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The HiGHS-based backends hand their row duals to check_solution (a wrong λ with those duals fails)."""
    ams = make_set(np.eye(3), -np.ones(3), np.ones(3), np.zeros(3))
    solver = make_lp_solver(method, ams)
    run = solver._run

    def shrink(d):
        raw = run(d)
        assert raw.dual is not None and raw.dual.shape == (3,)
        return type(raw)(raw.status, raw.message, raw.z * 0.5, raw.t * 0.5, raw.dual)

    monkeypatch.setattr(solver, "_run", shrink)
    sol = solver.solve(np.array([1.0, 0.0, 0.0]))
    assert sol.status == "check_failed" and "not proved optimal" in sol.message


# ------------------------------------------------------------------------ the base class
def test_backend_defaults_and_its_one_solve_path():
    """A backend warm-starts by default, names its pip package when missing, maps an unknown solver status to
    "failed" and keeps the solver's message."""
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
