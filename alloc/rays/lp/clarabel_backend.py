"""The ``"lp:clarabel"`` backend: one persistent Clarabel interior-point solver per set.

Clarabel solves ``min q'x  s.t.  A x + s = b,  s in K``.  The LP is the scaled
ray LP of :class:`~alloc.rays.lp._scaled_lp.ScaledRayLP` (``G z - t d_hat = c``,
``-1 <= z <= 1``, ``t >= 0``; rows of unit size, unit box, unit direction).
With ``x = (z, t)``::

    [ G   -d_hat ]        [ c ]   ZeroConeT(k)
    [ I    0     ] x + s = [ 1 ]   NonnegativeConeT(2 m + 1)
    [ -I   0     ]        [ 1 ]
    [ 0   -1     ]        [ 0 ]

and ``q = (0, ..., 0, -1)``, ``P = 0``.  Every entry of the ``G`` block and of
the ``t`` column is stored (explicit zeros kept), so between directions only
the ``k`` values of the ``t`` column change, through
``DefaultSolver.update(A=(indices, values))`` (a partial update of ``A``'s
non-zero values; it needs ``presolve_enable = False``).  Interior-point
methods have no warm start, so ``warm_start`` has no effect here: the
persistent solver only saves the setup (allocation, symbolic factorisation).

The optimality certificate is ``DefaultSolution.z[:k]``, Clarabel's dual
variables of the zero-cone (equality) rows; with Clarabel's convention
(``q + A' z = 0``, ``z`` in the dual cone) they satisfy ``z·d_hat < 0`` here,
which the common path turns round.

Failures: ``DefaultSolver`` rejecting the data (Clarabel raises a bare
``Exception``, "Bad input data: ...") or not allowing data updates is a
model-level failure, :class:`~alloc.errors.SolverFailedError`.  Per direction,
``update`` or ``solve`` raising an ``Exception`` gives that direction the
status ``"failed"``, as does a solver status other than ``Solved``/
``AlmostSolved`` and the infeasibility ones (e.g. ``NumericalError``,
``MaxIterations``); a Rust panic (``PanicException``, a ``BaseException``)
raises :class:`~alloc.errors.SolverFailedError`, since the solver's state
cannot be trusted after it (:func:`~alloc.rays.lp._backend.solver_exception`).
"""

from __future__ import annotations

from types import ModuleType
from typing import ClassVar

import numpy as np

from ._backend import LPRayBackend, RawAnswer, solver_exception, solver_failed
from ._scaled_lp import ScaledRayLP

__all__ = ["CLARABEL_TOL", "ClarabelRaySolver"]

#: Tolerances given to Clarabel (tol_gap_abs, tol_gap_rel, tol_feas, tol_infeas_*).
CLARABEL_TOL: float = 1e-10


class ClarabelRaySolver(LPRayBackend):
    """Ray LP solver on a persistent ``clarabel.DefaultSolver``.

    Parameters
    ----------
    ams : SetData
        The set: ``B`` (k, m), ``u_min`` (m,), ``u_max`` (m,), ``origin`` (k,), ``k``, ``m``.
    warm_start : bool, default True
        Accepted for a uniform interface; Clarabel has no warm start, so it has no effect.

    Attributes
    ----------
    method : str
        ``"lp:clarabel"``.
    warm_start : bool

    Raises
    ------
    SolverUnavailableError
        If clarabel is not installed.
    SolverFailedError
        If Clarabel rejects the model's data or does not allow data updates on it.
    """

    method = "lp:clarabel"
    package = "clarabel"
    STATUS_MAP: ClassVar[dict[object, str]] = {
        "Solved": "optimal",
        "AlmostSolved": "optimal",  # reported only if the common path proves it (and within SOLVER_TOL of its answer)
        "PrimalInfeasible": "infeasible",
        "AlmostPrimalInfeasible": "infeasible",
        "DualInfeasible": "unbounded",
        "AlmostDualInfeasible": "unbounded",
    }

    def _build(self, clarabel: ModuleType, p: ScaledRayLP) -> None:
        from scipy import sparse

        k, m = p.k, p.m
        # CSC by hand so the pattern (explicit zeros included) is fixed.
        per_col = k + 2
        nnz = m * per_col + k + 1
        indptr = np.empty(m + 2, dtype=np.int64)
        indptr[: m + 1] = np.arange(m + 1) * per_col
        indptr[m + 1] = nnz
        indices = np.empty(nnz, dtype=np.int64)
        data = np.empty(nnz)
        for j in range(m):
            a = j * per_col
            indices[a : a + k] = np.arange(k)
            data[a : a + k] = p.G[:, j]
            indices[a + k] = k + j
            data[a + k] = 1.0
            indices[a + k + 1] = k + m + j
            data[a + k + 1] = -1.0
        a = m * per_col
        indices[a : a + k] = np.arange(k)
        data[a : a + k] = -1.0  # placeholder, set per direction (kept non-zero)
        indices[a + k] = k + 2 * m
        data[a + k] = -1.0
        n_rows = k + 2 * m + 1
        A = sparse.csc_matrix((data, indices, indptr), shape=(n_rows, m + 1))
        b = np.concatenate([p.c, np.ones(2 * m), [0.0]])
        q = np.zeros(m + 1)
        q[m] = -1.0
        P = sparse.csc_matrix((m + 1, m + 1))
        cones = [clarabel.ZeroConeT(k), clarabel.NonnegativeConeT(2 * m + 1)]

        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # required for data updates
        settings.input_sparse_dropzeros = False
        settings.tol_gap_abs = CLARABEL_TOL
        settings.tol_gap_rel = CLARABEL_TOL
        settings.tol_feas = CLARABEL_TOL
        settings.tol_infeas_abs = CLARABEL_TOL
        settings.tol_infeas_rel = CLARABEL_TOL
        settings.tol_ktratio = 1e-8

        try:
            self._solver = clarabel.DefaultSolver(P, q, A, b, cones, settings)
        except Exception as exc:  # noqa: BLE001 - Clarabel raises a bare Exception for bad data
            if isinstance(exc, MemoryError):
                raise
            raise solver_failed(
                self.method, f"clarabel rejected the ray LP model ({n_rows} rows, {m + 1} columns): "
                f"DefaultSolver raised {type(exc).__name__}: {exc}"
            ) from exc
        if not self._solver.is_data_update_allowed():
            raise solver_failed(
                self.method,
                f"clarabel {getattr(clarabel, '__version__', '?')} does not allow data updates on the ray LP "
                "solver (is_data_update_allowed() is False; presolve_enable = False was set)",
            )
        self._lam_idx = np.arange(a, a + k, dtype=np.int64)
        self._m = m
        self._k = k

    def _run(self, d_hat: np.ndarray) -> RawAnswer:
        solver = self._solver
        try:
            solver.update(A=(self._lam_idx, -d_hat))
        except BaseException as exc:
            return solver_exception(self.method, "clarabel update", exc)
        try:
            sol = solver.solve()
        except BaseException as exc:  # a numerical failure (status "failed") or a panic (SolverFailedError)
            return solver_exception(self.method, "clarabel solve", exc)
        status = str(sol.status)
        if status not in ("Solved", "AlmostSolved"):
            return RawAnswer(status, status)
        x = np.asarray(sol.x)
        m = self._m
        return RawAnswer(status, status, x[:m], float(x[m]), np.asarray(sol.z)[: self._k].copy())
