"""The ``"scipy"`` backend: ``scipy.optimize.linprog(method="highs")``, built afresh per direction.

The baseline a user would write, on the scaled ray LP of
:class:`~alloc.rays.lp._scaled_lp.ScaledRayLP`: variables ``x = (z, t)``,
objective ``(0, ..., 0, -1)``, ``A_eq = [G, -d_hat]``, ``b_eq = c`` and bounds
``-1 <= z <= 1``, ``t >= 0``.  The optimality certificate is
``res.eqlin.marginals`` (HiGHS's row duals as linprog reports them, any sign).
``warm_start`` has no effect.

Failures: ``linprog`` raising ``ValueError`` or ``RuntimeError`` (or returning a
status other than 0, 2, 3, e.g. 4 "numerical difficulties") gives that
direction the status ``"failed"``; another exception (``TypeError`` from an
incompatible scipy, ...) raises :class:`~alloc.errors.SolverFailedError`
(:func:`~alloc.rays.lp._backend.solver_exception`).
"""

from __future__ import annotations

from types import ModuleType
from typing import ClassVar

import numpy as np

from ._backend import LPRayBackend, RawAnswer, solver_exception
from ._packages import HIGHS_FEASIBILITY_TOL
from ._scaled_lp import ScaledRayLP

__all__ = ["ScipyRaySolver"]


class ScipyRaySolver(LPRayBackend):
    """Ray LP solver calling ``scipy.optimize.linprog`` once per direction.

    Parameters
    ----------
    ams : SetData
        The set: ``B`` (k, m), ``u_min`` (m,), ``u_max`` (m,), ``origin`` (k,), ``k``, ``m``.
    warm_start : bool, default True
        Accepted for a uniform interface; linprog has no warm start.

    Attributes
    ----------
    method : str
        ``"scipy"``.
    warm_start : bool

    Raises
    ------
    SolverUnavailableError
        If scipy is not installed.
    """

    method = "scipy"
    package = "scipy.optimize"
    pip_name = "scipy"
    STATUS_MAP: ClassVar[dict[object, str]] = {0: "optimal", 2: "infeasible", 3: "unbounded"}

    def _build(self, optimize: ModuleType, p: ScaledRayLP) -> None:
        self._linprog = optimize.linprog
        self._G = p.G
        self._b_eq = p.c
        self._m = p.m
        self._cost = np.zeros(p.m + 1)
        self._cost[p.m] = -1.0
        self._bounds = np.column_stack([np.append(-np.ones(p.m), 0.0), np.append(np.ones(p.m), np.inf)])
        self._options = {
            "primal_feasibility_tolerance": HIGHS_FEASIBILITY_TOL,
            "dual_feasibility_tolerance": HIGHS_FEASIBILITY_TOL,
        }

    def _run(self, d_hat: np.ndarray) -> RawAnswer:
        m = self._m
        A_eq = np.column_stack([self._G, -d_hat])
        try:
            res = self._linprog(
                self._cost, A_eq=A_eq, b_eq=self._b_eq, bounds=self._bounds, method="highs", options=self._options
            )
        except BaseException as exc:
            return solver_exception(self.method, "linprog", exc)
        if res.x is None:
            return RawAnswer(int(res.status), str(res.message))
        x = np.asarray(res.x)
        dual = None if getattr(res, "eqlin", None) is None else np.asarray(res.eqlin.marginals, dtype=float)
        return RawAnswer(int(res.status), str(res.message), x[:m], float(x[m]), dual)
