"""The ``"lp:highs"`` backend: one persistent HiGHS model per set, driven through highspy.

The model is the scaled ray LP of :class:`~alloc.rays.lp._scaled_lp.ScaledRayLP`:
columns ``(z_1..z_m, t)`` with ``-1 <= z <= 1``, ``t >= 0``, and ``k``
equality rows ``G z - t d_hat = c``; the objective is ``min -t``.  Only the
``k`` coefficients of the ``t`` column change between directions
(``Highs.changeCoeff``).  The answer carries HiGHS's row duals
(``HighsSolution.row_dual``), which the common path checks as the optimality
certificate (any sign convention is accepted there).

Failures: ``passModel`` returning ``kError`` (or raising: see
:class:`~alloc.rays.lp._backend.LPRayBackend`) is a model-level failure,
:class:`~alloc.errors.SolverFailedError`.  Per direction,
``changeCoeff`` or ``run`` returning ``kError``, or highspy raising a
``RuntimeError``/``ValueError`` (a C++ exception), gives that direction the
status ``"failed"``; other exceptions are mapped by
:func:`~alloc.rays.lp._backend.solver_exception`.
"""

from __future__ import annotations

from types import ModuleType
from typing import ClassVar

import numpy as np

from ._backend import LPRayBackend, RawAnswer, solver_exception, solver_failed
from ._packages import HIGHS_FEASIBILITY_TOL, quiet_highs
from ._scaled_lp import ScaledRayLP

__all__ = ["HighsRaySolver"]


class HighsRaySolver(LPRayBackend):
    """Ray LP solver on a persistent highspy model.

    Parameters
    ----------
    ams : SetData
        The set: ``B`` (k, m), ``u_min`` (m,), ``u_max`` (m,), ``origin`` (k,), ``k``, ``m``.
    warm_start : bool, default True
        True keeps the simplex basis between directions (a hot start).  False
        clears the solver state (``Highs.clearSolver``) before every run, a
        cold start, for when hot starts are suspect.

    Attributes
    ----------
    method : str
        ``"lp:highs"``.
    warm_start : bool

    Raises
    ------
    SolverUnavailableError
        If highspy is not installed.
    SolverFailedError
        If highspy rejects the model (``passModel`` returns ``kError``).
    """

    method = "lp:highs"
    package = "highspy"
    STATUS_MAP: ClassVar[dict[object, str]] = {"kOptimal": "optimal", "kInfeasible": "infeasible", "kUnbounded": "unbounded"}

    def _build(self, highspy: ModuleType, p: ScaledRayLP) -> None:
        k, m = p.k, p.m
        h = quiet_highs(highspy)
        h.setOptionValue("primal_feasibility_tolerance", HIGHS_FEASIBILITY_TOL)
        h.setOptionValue("dual_feasibility_tolerance", HIGHS_FEASIBILITY_TOL)

        lp = highspy.HighsLp()
        lp.num_col_ = m + 1
        lp.num_row_ = k
        cost = np.zeros(m + 1)
        cost[m] = -1.0
        lp.col_cost_ = cost
        lp.col_lower_ = np.append(-np.ones(m), 0.0)
        lp.col_upper_ = np.append(np.ones(m), highspy.kHighsInf)
        lp.row_lower_ = p.c.copy()
        lp.row_upper_ = p.c.copy()
        # Column-wise G (its non-zeros); the t column starts empty and is set per direction.
        col_j, row_i = np.nonzero(p.G.T)  # non-zeros of G sorted by column, then row
        start = np.zeros(m + 2, dtype=np.int32)
        np.cumsum(np.bincount(col_j, minlength=m), out=start[1 : m + 1])
        start[m + 1] = start[m]
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = start
        lp.a_matrix_.index_ = row_i.astype(np.int32)
        lp.a_matrix_.value_ = p.G[row_i, col_j].copy()
        status = h.passModel(lp)  # an exception here becomes SolverFailedError in LPRayBackend.__init__
        if status == highspy.HighsStatus.kError:
            raise solver_failed(
                self.method,
                f"highspy rejected the ray LP model ({k} rows, {m + 1} columns): passModel returned kError "
                "(HiGHS's own log is off)",
            )

        self._h = h
        self._k = k
        self._m = m
        self._error = highspy.HighsStatus.kError
        self._names: dict[object, str] = {}  # model status -> its name and HiGHS's text, filled on first sight

    def _run(self, d_hat: np.ndarray) -> RawAnswer:
        h = self._h
        m = self._m
        change = h.changeCoeff
        error = self._error
        try:
            for i, value in enumerate((-d_hat).tolist()):
                if change(i, m, value) == error:
                    return RawAnswer("change_error", f"{self.method}: HiGHS changeCoeff({i}, {m}) returned kError")
            if not self.warm_start:
                h.clearSolver()
            run_status = h.run()
            model_status = h.getModelStatus()
        except BaseException as exc:
            return solver_exception(self.method, "HiGHS run", exc)
        known = self._names.get(model_status)
        if known is None:
            known = self._names[model_status] = (model_status.name, h.modelStatusToString(model_status))
        name, message = known
        if run_status == error:
            return RawAnswer("run_error", f"{self.method}: HiGHS run returned kError (model status {message})")
        if name == "kOptimal":
            try:
                sol = h.getSolution()
            except BaseException as exc:
                return solver_exception(self.method, "HiGHS getSolution", exc)
            x = np.array(sol.col_value)
            return RawAnswer(name, message, x[:m], float(x[m]), np.array(sol.row_dual))
        return RawAnswer(name, message)
