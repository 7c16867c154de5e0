"""The ``"cvxpy:HIGHS"`` and ``"cvxpy:CLARABEL"`` backends: one DPP cvxpy problem per set.

The problem is the scaled ray LP of :class:`~alloc.rays.lp._scaled_lp.ScaledRayLP`
with the scaled direction a ``cvxpy.Parameter(k)``::

    maximise t  s.t.  G z - t d_hat == c,  -1 <= z <= 1,  t >= 0

built once in the constructor (it is DPP: ``problem.is_dpp()`` is True), so
cvxpy compiles it on the first solve and afterwards only re-applies the
parameter.  Each solve sets ``d_hat.value`` and calls
``problem.solve(solver=...)`` with ``warm_start`` passed through (HiGHS then
starts from the previous solution; Clarabel re-uses its solver object and
updates its data).  The optimality certificate is the equality constraint's
``dual_value`` (cvxpy's Lagrange multipliers, one per row; the common path
accepts either sign).

Failures: a problem that is not DPP, or cvxpy raising while the problem is
built, is a model-level failure, :class:`~alloc.errors.SolverFailedError`.
``problem.solve`` raising ``cvxpy.error.SolverError`` (the solver reported an
error), ``ValueError`` (e.g. "Cannot unpack invalid solution" for a status
cvxpy does not know), ``RuntimeError`` or Clarabel's bare ``Exception`` gives
that direction the status ``"failed"`` (the problem's stale status and values
are not read); anything else is mapped by
:func:`~alloc.rays.lp._backend.solver_exception`.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any, ClassVar

import numpy as np

from ...errors import SolverUnavailableError
from ._backend import LPRayBackend, RawAnswer, solver_exception, solver_failed
from ._packages import HIGHS_FEASIBILITY_TOL, quiet_highs, require_package
from ._problem import SetData
from ._scaled_lp import ScaledRayLP

__all__ = ["CvxpyClarabelRaySolver", "CvxpyHighsRaySolver", "CvxpyRaySolver"]


class CvxpyRaySolver(LPRayBackend):
    """Ray LP solver through cvxpy with one of its installed solvers.

    Subclasses fix the solver (:class:`CvxpyHighsRaySolver`,
    :class:`CvxpyClarabelRaySolver`); a new cvxpy solver needs one subclass
    and one registry line.

    Parameters
    ----------
    ams : SetData
        The set: ``B`` (k, m), ``u_min`` (m,), ``u_max`` (m,), ``origin`` (k,), ``k``, ``m``.
    warm_start : bool, default True
        Passed to ``problem.solve``.

    Attributes
    ----------
    method : str
        ``"cvxpy:<SOLVER>"``.
    solver : str
        The cvxpy solver name.
    warm_start : bool

    Raises
    ------
    SolverUnavailableError
        If cvxpy is missing or the solver is not in ``cvxpy.installed_solvers()``.
    SolverFailedError
        If the problem cvxpy builds is not DPP (it would be recompiled on every solve).
    """

    solver: ClassVar[str] = ""
    solver_pip_name: ClassVar[str] = ""
    solver_options: ClassVar[dict[str, Any]] = {}
    method: ClassVar[str] = ""
    package = "cvxpy"
    #: ``optimal_inaccurate`` is reported only if the common path proves the answer (and it is within SOLVER_TOL).
    STATUS_MAP: ClassVar[dict[object, str]] = {
        "optimal": "optimal",
        "optimal_inaccurate": "optimal",
        "infeasible": "infeasible",
        "unbounded": "unbounded",
    }

    @classmethod
    def is_available(cls) -> bool:
        """True if cvxpy imports and lists the solver among its installed solvers."""
        try:
            import cvxpy
        except ImportError:
            return False
        return cls.solver in cvxpy.installed_solvers()

    def _build(self, cp: ModuleType, p: ScaledRayLP) -> None:
        if self.solver not in cp.installed_solvers():
            raise SolverUnavailableError(
                f"method {self.method!r} needs cvxpy's {self.solver} solver, which is not installed "
                f"(cvxpy.installed_solvers() = {cp.installed_solvers()}): pip install {self.solver_pip_name}"
            )
        self._cp = cp
        self._z = cp.Variable(p.m, name="z")
        self._t = cp.Variable(nonneg=True, name="t")
        self._d = cp.Parameter(p.k, name="d_hat")
        constraints = [
            p.G @ self._z - self._t * self._d == p.c,
            self._z >= -1.0,
            self._z <= 1.0,
        ]
        self._rows = constraints[0]
        self._prob = cp.Problem(cp.Maximize(self._t), constraints)
        if not self._prob.is_dpp():  # a guard on cvxpy's behaviour
            raise solver_failed(
                self.method,
                f"cvxpy {cp.__version__} does not accept the ray LP as DPP (problem.is_dpp() is False), "
                "so it would be recompiled on every solve",
            )
        self._options = dict(self.solver_options)

    def _run(self, d_hat: np.ndarray) -> RawAnswer:
        cp = self._cp
        try:
            self._d.value = d_hat
            self._prob.solve(solver=self.solver, warm_start=self.warm_start, **self._options)
        except BaseException as exc:
            # Returns a "failed" answer at once: after a raise, problem.status and the values are the last solve's.
            return solver_exception(self.method, "problem.solve", exc, (cp.error.SolverError,))
        status = str(self._prob.status)
        if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            return RawAnswer(status, status)
        z, t, y = self._z.value, self._t.value, self._rows.dual_value
        return RawAnswer(
            status,
            status,
            None if z is None else np.asarray(z, dtype=float),
            None if t is None else float(t),
            None if y is None else np.asarray(y, dtype=float).reshape(-1),
        )


class CvxpyHighsRaySolver(CvxpyRaySolver):
    """:class:`CvxpyRaySolver` with HiGHS (``"cvxpy:HIGHS"``).

    Parameters
    ----------
    ams : SetData
        The set: ``B`` (k, m), ``u_min`` (m,), ``u_max`` (m,), ``origin`` (k,), ``k``, ``m``.
    warm_start : bool, default True
        Passed to ``problem.solve`` (HiGHS then starts from the previous solution).

    Raises
    ------
    SolverUnavailableError
        If highspy or cvxpy is missing, or cvxpy does not list HIGHS among its
        installed solvers.
    """

    method = "cvxpy:HIGHS"
    solver = "HIGHS"
    solver_pip_name = "highspy"
    solver_options: ClassVar[dict[str, Any]] = {
        "primal_feasibility_tolerance": HIGHS_FEASIBILITY_TOL,
        "dual_feasibility_tolerance": HIGHS_FEASIBILITY_TOL,
    }

    def __init__(self, ams: SetData, *, warm_start: bool = True) -> None:
        quiet_highs(require_package("highspy", self.method))  # HiGHS prints its banner only once per process
        super().__init__(ams, warm_start=warm_start)


class CvxpyClarabelRaySolver(CvxpyRaySolver):
    """:class:`CvxpyRaySolver` with Clarabel (``"cvxpy:CLARABEL"``), tolerances tightened to 1e-10."""

    method = "cvxpy:CLARABEL"
    solver = "CLARABEL"
    solver_pip_name = "clarabel"
    solver_options: ClassVar[dict[str, Any]] = {
        "tol_gap_abs": 1e-10,
        "tol_gap_rel": 1e-10,
        "tol_feas": 1e-10,
        "tol_infeas_abs": 1e-10,
        "tol_infeas_rel": 1e-10,
        "tol_ktratio": 1e-8,
    }
