"""Independent references for the least-squares allocators: the best moment by BVLS, a box QP by Clarabel, and
min ||A u - b||^2 on the box by Clarabel."""

from __future__ import annotations

import numpy as np
import pytest


def best_moment(A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``A u_1`` for ``u_1`` minimising ``||A u - b||`` on the box (scipy's BVLS, run to convergence), shape (k,)."""
    from scipy.optimize import lsq_linear

    sol = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15, lsmr_tol=None, max_iter=2000)
    assert sol.status > 0, sol.message
    return A @ np.clip(sol.x, lo, hi)


def box_qp(Pm: np.ndarray, q: np.ndarray, A: np.ndarray, y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``argmin u'Pm u / 2 + q'u`` subject to ``A u = y`` and ``lo <= u <= hi``, by Clarabel (gaps 1e-12) in the unit box."""
    import clarabel
    from scipy import sparse

    k, m = A.shape
    mid, half = (lo + hi) / 2.0, (hi - lo) / 2.0  # u = mid + half z, z in [-1, 1]
    P = sparse.csc_matrix(half[:, None] * Pm * half[None, :])
    qz = half * (Pm @ mid + q)
    Acon = sparse.csc_matrix(np.vstack([A * half[None, :], np.eye(m), -np.eye(m)]))
    bcon = np.concatenate([y - A @ mid, np.ones(m), np.ones(m)])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    settings.max_iter = 400
    sol = clarabel.DefaultSolver(P, qz, Acon, bcon, [clarabel.ZeroConeT(k), clarabel.NonnegativeConeT(2 * m)], settings).solve()
    assert str(sol.status) in ("Solved", "AlmostSolved"), sol.status
    return np.clip(mid + half * np.array(sol.x), lo, hi)


def clarabel_wls(A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The same QP, min ||A u - b||^2 on the box, by Clarabel (residual form r = A u - b, u scaled to [-1, 1])."""
    clarabel = pytest.importorskip("clarabel")
    from scipy import sparse

    p, m = A.shape
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    P = sparse.triu(sparse.block_diag([sparse.csc_matrix((m, m)), 2 * sparse.eye(p)]), format="csc")
    A_eq = np.hstack([A * half, -np.eye(p)])
    A_box = np.vstack([np.hstack([np.eye(m), np.zeros((m, p))]), np.hstack([-np.eye(m), np.zeros((m, p))])])
    settings_ = clarabel.DefaultSettings()
    settings_.verbose = False
    settings_.tol_gap_abs = settings_.tol_gap_rel = settings_.tol_feas = 1e-12
    settings_.tol_ktratio = 1e-10
    solver = clarabel.DefaultSolver(
        P,
        np.zeros(m + p),
        sparse.csc_matrix(np.vstack([A_eq, A_box])),
        np.concatenate([b - A @ mid, np.ones(2 * m)]),
        [clarabel.ZeroConeT(p), clarabel.NonnegativeConeT(2 * m)],
        settings_,
    )
    sol = solver.solve()
    assert str(sol.status) == "Solved", sol.status
    return mid + half * np.array(sol.x[:m])
