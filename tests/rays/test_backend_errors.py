"""Every way an LP backend can fail ends in alloc's own error or a per-direction status (issue 23, point 6).

Each backend is driven into its failure paths with monkeypatch:

* model-level failures (the library rejects the model, the problem is not DPP,
  data updates are not allowed, an exception that says the library does not
  work here, a Rust panic) raise :class:`~alloc.errors.SolverFailedError`,
  also a ``RuntimeError``, naming the backend;
* a solver that fails on one direction gives that direction the status
  ``"failed"`` (message naming the backend) and the batch goes on;
* through the CLI a model-level failure is exit status 2 and one line
  ``alloc: error: <backend>: ...`` on stderr, no traceback.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from conftest import assert_message

from alloc import AttainableMomentSet
from alloc.cli import main
from alloc.errors import AllocError, SolverFailedError
from alloc.rays import solve_rays
from alloc.rays.lp import make_lp_solver
from alloc.rays.lp._backend import solver_exception

DIRECTIONS = np.array([[1.0, 0.2, -0.3], [-0.4, 1.0, 0.5], [0.3, -0.6, 1.0]])


@pytest.fixture(scope="module")
def ams() -> AttainableMomentSet:
    rng = np.random.default_rng(3)
    B = rng.standard_normal((3, 6))
    u_min = -rng.random(6) - 0.05
    u_max = rng.random(6) + 0.1
    return AttainableMomentSet(B, u_min, u_max, origin=B @ (0.4 * u_min + 0.6 * u_max))


def fail_on_call(n: int, real, error):
    """A replacement for ``real`` that does ``error(*args)`` on its n-th call (0-based), else calls ``real``."""
    calls = {"n": 0}

    def fake(*args, **kwargs):
        i = calls["n"]
        calls["n"] += 1
        if i == n:
            return error(*args, **kwargs)
        return real(*args, **kwargs)

    return fake


def raiser(exc: BaseException):
    def raise_it(*args, **kwargs):
        raise exc

    return raise_it


def assert_solver_failed(info: pytest.ExceptionInfo, method: str) -> None:
    err = info.value
    assert isinstance(err, SolverFailedError)
    assert isinstance(err, RuntimeError) and isinstance(err, AllocError)
    text = str(err)
    assert text.startswith(f"{method}: "), text
    assert "\n" not in text
    assert "try another LP backend" in text


def assert_one_direction_failed(res, method: str, index: int = 1) -> None:
    """Direction ``index`` failed (NaN scale), the others were solved."""
    n = len(res.status)
    assert res.status[index] == "failed", res.status
    assert np.isnan(res.scale[index])
    others = [i for i in range(n) if i != index]
    assert all(res.status[i] == "optimal" for i in others), res.status
    assert np.all(np.isfinite(res.scale[others]))


def assert_cli_error(capsys, argv: list[str], method: str) -> str:
    capsys.readouterr()
    status = main(argv)
    out, err = capsys.readouterr()
    assert status == 2, (out, err)
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"alloc: error: {method}: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture
def directions_file(tmp_path) -> str:
    """Three directions for the built-in set ``admire`` (k = 3), as a CSV file."""
    path = tmp_path / "d.csv"
    np.savetxt(path, DIRECTIONS, delimiter=",")
    return str(path)


def scale_argv(directions_file: str, method: str, tmp_path) -> list[str]:
    return ["scale", "--set", "admire", "--directions", directions_file, "--method", method,
            "--out", str(tmp_path / "scale.csv")]


# --------------------------------------------------------------------------------------------- the mapping itself


def test_solver_exception_maps_by_kind():
    ans = solver_exception("lp:x", "solve", ValueError("Cannot unpack\ninvalid   solution"))
    assert ans.status == "error"
    assert ans.message == "lp:x: solve raised ValueError: Cannot unpack invalid solution"
    assert solver_exception("lp:x", "solve", Exception("Bad input data")).status == "error"  # clarabel's bare one
    assert solver_exception("lp:x", "solve", ZeroDivisionError("x")).status == "error"

    class LibraryError(Exception):
        pass

    assert solver_exception("lp:x", "solve", LibraryError("x"), (LibraryError,)).status == "error"
    for exc in (TypeError("bad keyword"), AttributeError("no such method"), NotImplementedError("n/a"), LibraryError("x")):
        with pytest.raises(SolverFailedError) as info:
            solver_exception("lp:x", "solve", exc)
        assert info.value.__cause__ is exc
        assert_solver_failed(info, "lp:x")

    class PanicException(BaseException):  # what pyo3 raises for a Rust panic
        pass

    with pytest.raises(SolverFailedError) as info:
        solver_exception("lp:x", "solve", PanicException("index out of bounds"))
    assert_message(info, "lp:x", "solve", "panicked")
    for exc in (KeyboardInterrupt(), MemoryError(), SolverFailedError("lp:y: own")):
        with pytest.raises(type(exc)):
            solver_exception("lp:x", "solve", exc)


def test_long_solver_text_is_cut():
    ans = solver_exception("lp:x", "solve", ValueError("x" * 5000))
    assert len(ans.message) < 400 and ans.message.endswith("...")


def test_solver_failed_error_pickles():
    err = SolverFailedError("lp:highs: highspy rejected the ray LP model")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is SolverFailedError and str(back) == str(err)


# ---------------------------------------------------------------------------------------------------- lp:highs


@pytest.fixture
def highspy():
    return pytest.importorskip("highspy")


def test_highs_pass_model_error_status(ams, highspy, monkeypatch):
    monkeypatch.setattr(highspy.Highs, "passModel", lambda self, lp: highspy.HighsStatus.kError)
    with pytest.raises(SolverFailedError) as info:
        make_lp_solver("lp:highs", ams)
    assert_solver_failed(info, "lp:highs")
    assert "passModel returned kError" in str(info.value)


def test_highs_pass_model_raises(ams, highspy, monkeypatch):
    monkeypatch.setattr(highspy.Highs, "passModel", raiser(RuntimeError("std::bad_cast")))
    with pytest.raises(SolverFailedError) as info:
        make_lp_solver("lp:highs", ams)
    assert_solver_failed(info, "lp:highs")
    assert "RuntimeError: std::bad_cast" in str(info.value)
    assert isinstance(info.value.__cause__, RuntimeError)


def test_highs_run_error_status_fails_one_direction(ams, highspy, monkeypatch):
    monkeypatch.setattr(highspy.Highs, "run", fail_on_call(1, highspy.Highs.run, lambda self: highspy.HighsStatus.kError))
    res = solve_rays(ams, DIRECTIONS, method="lp:highs")
    assert_one_direction_failed(res, "lp:highs")


def test_highs_run_raising_fails_one_direction(ams, highspy, monkeypatch):
    monkeypatch.setattr(highspy.Highs, "run", fail_on_call(1, highspy.Highs.run, raiser(RuntimeError("HiGHS internal"))))
    solver = make_lp_solver("lp:highs", ams)
    first, second, third = (solver.solve(d) for d in DIRECTIONS)
    assert first.ok and third.ok
    assert second.status == "failed"
    assert second.message == "lp:highs: HiGHS run raised RuntimeError: HiGHS internal"


def test_highs_change_coeff_error_fails_one_direction(ams, highspy, monkeypatch):
    real = highspy.Highs.changeCoeff
    calls = {"n": 0}

    def change(self, *args):
        calls["n"] += 1
        return highspy.HighsStatus.kError if calls["n"] == 4 else real(self, *args)  # the 2nd direction's first row

    monkeypatch.setattr(highspy.Highs, "changeCoeff", change)
    solver = make_lp_solver("lp:highs", ams)
    sols = [solver.solve(d) for d in DIRECTIONS]
    assert [s.status for s in sols] == ["optimal", "failed", "optimal"]
    assert sols[1].message.startswith("lp:highs: HiGHS changeCoeff(0, 6) returned kError")


def test_highs_run_type_error_is_solver_failed(ams, highspy, monkeypatch):
    monkeypatch.setattr(highspy.Highs, "run", raiser(TypeError("run(): incompatible function arguments")))
    solver = make_lp_solver("lp:highs", ams)
    with pytest.raises(SolverFailedError) as info:
        solver.solve(DIRECTIONS[0])
    assert_solver_failed(info, "lp:highs")


def test_highs_keyboard_interrupt_is_not_mapped(ams, highspy, monkeypatch):
    monkeypatch.setattr(highspy.Highs, "run", raiser(KeyboardInterrupt()))
    solver = make_lp_solver("lp:highs", ams)
    with pytest.raises(KeyboardInterrupt):
        solver.solve(DIRECTIONS[0])


def test_highs_cli_scale(ams, highspy, monkeypatch, capsys, directions_file, tmp_path):
    monkeypatch.setattr(highspy.Highs, "passModel", lambda self, lp: highspy.HighsStatus.kError)
    line = assert_cli_error(capsys, scale_argv(directions_file, "lp:highs", tmp_path), "lp:highs")
    assert "highspy rejected the ray LP model" in line
    assert not (tmp_path / "scale.csv").exists()


def test_highs_cli_scale_one_direction_failed(highspy, monkeypatch, capsys, directions_file, tmp_path):
    monkeypatch.setattr(highspy.Highs, "run", fail_on_call(1, highspy.Highs.run, lambda self: highspy.HighsStatus.kError))
    assert main(scale_argv(directions_file, "lp:highs", tmp_path)) == 0
    text = (tmp_path / "scale.csv").read_text()
    assert "failed" in text and "optimal" in text


def test_highs_cli_verify(highspy, monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(highspy.Highs, "passModel", lambda self, lp: highspy.HighsStatus.kError)
    argv = ["verify", "--set", "admire", "--methods", "hrep", "lp:highs", "--directions", "5", "--single-calls", "1",
            "--no-figures", "--quiet", "--out", str(tmp_path / "verify")]
    assert_cli_error(capsys, argv, "lp:highs")
    assert not (tmp_path / "verify").exists()


# ------------------------------------------------------------------------------------------------- lp:clarabel


@pytest.fixture
def clarabel():
    return pytest.importorskip("clarabel")


class WrappedSolver:
    """A ``clarabel.DefaultSolver`` (a Rust object: its methods cannot be patched) with methods to override."""

    def __init__(self, real, overrides: dict):
        self._real = real
        self._overrides = overrides

    def __getattr__(self, name):
        if name in self._overrides:
            return self._overrides[name]
        return getattr(self._real, name)


def wrap_clarabel(clarabel, monkeypatch, **overrides) -> None:
    real = clarabel.DefaultSolver
    monkeypatch.setattr(clarabel, "DefaultSolver", lambda *args: WrappedSolver(real(*args), overrides))


def test_clarabel_rejects_data(ams, clarabel, monkeypatch):
    monkeypatch.setattr(clarabel, "DefaultSolver", raiser(Exception("Bad input data: A and b incompatible dimensions")))
    with pytest.raises(SolverFailedError) as info:
        make_lp_solver("lp:clarabel", ams)
    assert_solver_failed(info, "lp:clarabel")
    assert "Bad input data: A and b incompatible dimensions" in str(info.value)


def test_clarabel_update_not_allowed(ams, clarabel, monkeypatch):
    wrap_clarabel(clarabel, monkeypatch, is_data_update_allowed=lambda: False)
    with pytest.raises(SolverFailedError) as info:
        make_lp_solver("lp:clarabel", ams)
    assert_solver_failed(info, "lp:clarabel")
    assert "does not allow data updates" in str(info.value)


def test_clarabel_update_raising_fails_one_direction(ams, clarabel, monkeypatch):
    calls = {"n": 0}

    def update(**kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise Exception("Data formatting error")  # what clarabel raises for a bad update
        return holder["real"].update(**kwargs)

    real = clarabel.DefaultSolver
    holder = {}

    def make(*args):
        holder["real"] = real(*args)
        return WrappedSolver(holder["real"], {"update": update})

    monkeypatch.setattr(clarabel, "DefaultSolver", make)
    res = solve_rays(ams, DIRECTIONS, method="lp:clarabel")
    assert_one_direction_failed(res, "lp:clarabel")


def test_clarabel_solve_raising_fails_one_direction(ams, clarabel, monkeypatch):
    real = clarabel.DefaultSolver
    calls = {"n": 0}

    def make(*args):
        solver = real(*args)

        def solve():
            calls["n"] += 1
            if calls["n"] == 2:
                raise Exception("numerical failure")
            return solver.solve()

        return WrappedSolver(solver, {"solve": solve})

    monkeypatch.setattr(clarabel, "DefaultSolver", make)
    solver = make_lp_solver("lp:clarabel", ams)
    sols = [solver.solve(d) for d in DIRECTIONS]
    assert [s.status for s in sols] == ["optimal", "failed", "optimal"]
    assert sols[1].message == "lp:clarabel: clarabel solve raised Exception: numerical failure"


def test_clarabel_panic_is_solver_failed(ams, clarabel, monkeypatch):
    class PanicException(BaseException):  # pyo3_runtime.PanicException derives from BaseException
        pass

    wrap_clarabel(clarabel, monkeypatch, solve=raiser(PanicException("attempt to subtract with overflow")))
    solver = make_lp_solver("lp:clarabel", ams)
    with pytest.raises(SolverFailedError) as info:
        solver.solve(DIRECTIONS[0])
    assert_solver_failed(info, "lp:clarabel")
    assert "panicked" in str(info.value) and "attempt to subtract with overflow" in str(info.value)


def test_clarabel_cli_scale(clarabel, monkeypatch, capsys, directions_file, tmp_path):
    monkeypatch.setattr(clarabel, "DefaultSolver", raiser(Exception("Bad input data:\nconstraint dimensions")))
    line = assert_cli_error(capsys, scale_argv(directions_file, "lp:clarabel", tmp_path), "lp:clarabel")
    assert "clarabel rejected the ray LP model" in line and "Bad input data: constraint dimensions" in line


# ------------------------------------------------------------------------------------------------------- cvxpy


def cvxpy_with(solver: str):
    cp = pytest.importorskip("cvxpy")
    if solver not in cp.installed_solvers():
        pytest.skip(f"cvxpy has no {solver} solver here")
    return cp


CVXPY_METHODS = [("cvxpy:HIGHS", "HIGHS"), ("cvxpy:CLARABEL", "CLARABEL")]


def test_cvxpy_not_dpp(ams, monkeypatch):
    cp = cvxpy_with("HIGHS")
    monkeypatch.setattr(cp.Problem, "is_dpp", lambda self, context="dcp": False)
    with pytest.raises(SolverFailedError) as info:
        make_lp_solver("cvxpy:HIGHS", ams)
    assert_solver_failed(info, "cvxpy:HIGHS")
    assert "DPP" in str(info.value)


@pytest.mark.parametrize(("method", "solver"), CVXPY_METHODS)
@pytest.mark.parametrize(
    "exc",
    [
        "solver_error",
        ValueError("Cannot unpack invalid solution: Solution(status=UNKNOWN, opt_val=None, primal_vars={}, ...)"),
        Exception("Bad input data"),  # clarabel's own, through cvxpy's interface
    ],
    ids=["SolverError", "unpack", "bare"],
)
def test_cvxpy_solve_raising_fails_one_direction(ams, monkeypatch, method, solver, exc):
    cp = cvxpy_with(solver)
    if exc == "solver_error":
        exc = cp.error.SolverError(f"Solver '{solver}' failed. Try another solver,\nor solve with verbose=True")
    monkeypatch.setattr(cp.Problem, "solve", fail_on_call(1, cp.Problem.solve, raiser(exc)))
    solver_ = make_lp_solver(method, ams)
    sols = [solver_.solve(d) for d in DIRECTIONS]
    # The failed direction does not take the previous solve's status and values (cvxpy leaves them).
    assert [s.status for s in sols] == ["optimal", "failed", "optimal"]
    assert sols[1].message.startswith(f"{method}: problem.solve raised {type(exc).__name__}: ")
    assert "\n" not in sols[1].message
    assert np.isnan(sols[1].scale)


def test_cvxpy_type_error_is_solver_failed(ams, monkeypatch):
    cp = cvxpy_with("HIGHS")
    monkeypatch.setattr(cp.Problem, "solve", raiser(TypeError("solve() got an unexpected keyword argument")))
    solver = make_lp_solver("cvxpy:HIGHS", ams)
    with pytest.raises(SolverFailedError) as info:
        solver.solve(DIRECTIONS[0])
    assert_solver_failed(info, "cvxpy:HIGHS")


def test_cvxpy_cli_scale(monkeypatch, capsys, directions_file, tmp_path):
    cp = cvxpy_with("HIGHS")
    monkeypatch.setattr(cp.Problem, "is_dpp", lambda self, context="dcp": False)
    line = assert_cli_error(capsys, scale_argv(directions_file, "cvxpy:HIGHS", tmp_path), "cvxpy:HIGHS")
    assert "DPP" in line


def test_cvxpy_cli_scale_type_error(monkeypatch, capsys, directions_file, tmp_path):
    cp = cvxpy_with("HIGHS")
    monkeypatch.setattr(cp.Problem, "solve", raiser(TypeError("solve() got an unexpected keyword argument 'x'")))
    line = assert_cli_error(capsys, scale_argv(directions_file, "cvxpy:HIGHS", tmp_path), "cvxpy:HIGHS")
    assert "problem.solve raised TypeError" in line


# ------------------------------------------------------------------------------------------------------- scipy


@pytest.mark.parametrize("exc", [ValueError("Invalid input for linprog"), RuntimeError("HiGHS failed")])
def test_scipy_linprog_raising_fails_one_direction(ams, monkeypatch, exc):
    solver = make_lp_solver("scipy", ams)
    monkeypatch.setattr(solver, "_linprog", fail_on_call(1, solver._linprog, raiser(exc)))
    sols = [solver.solve(d) for d in DIRECTIONS]
    assert [s.status for s in sols] == ["optimal", "failed", "optimal"]
    assert sols[1].message == f"scipy: linprog raised {type(exc).__name__}: {exc}"


def test_scipy_type_error_is_solver_failed(ams, monkeypatch):
    solver = make_lp_solver("scipy", ams)
    monkeypatch.setattr(solver, "_linprog", raiser(TypeError("linprog() got an unexpected keyword argument")))
    with pytest.raises(SolverFailedError) as info:
        solver.solve(DIRECTIONS[0])
    assert_solver_failed(info, "scipy")


def test_scipy_cli_scale(monkeypatch, capsys, directions_file, tmp_path):
    import scipy.optimize

    monkeypatch.setattr(scipy.optimize, "linprog", raiser(TypeError("linprog() got an unexpected keyword 'options'")))
    line = assert_cli_error(capsys, scale_argv(directions_file, "scipy", tmp_path), "scipy")
    assert "linprog raised TypeError" in line


# ------------------------------------------------------------------------------------------ direct allocation


def test_direct_allocation_lp_failure_is_solver_failed(ams, highspy, monkeypatch):
    from alloc.allocation import direct_allocation

    monkeypatch.setattr(highspy.Highs, "passModel", lambda self, lp: highspy.HighsStatus.kError)
    with pytest.raises(SolverFailedError) as info:
        direct_allocation(ams, DIRECTIONS, solver="lp:highs")
    assert_solver_failed(info, "lp:highs")


def test_direct_allocation_one_demand_failed(ams, highspy, monkeypatch):
    from alloc.allocation import direct_allocation

    monkeypatch.setattr(highspy.Highs, "run", fail_on_call(1, highspy.Highs.run, lambda self: highspy.HighsStatus.kError))
    res = direct_allocation(ams, DIRECTIONS, solver="lp:highs")
    assert list(res.status) == ["optimal", "failed", "optimal"]
    assert np.all(np.isnan(res.u[1])) and np.all(np.isfinite(res.u[[0, 2]]))
