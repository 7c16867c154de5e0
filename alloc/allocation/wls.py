"""Weighted least-squares allocation by a primal active-set method, vectorised over demands.

The problem (QCAT ``wls_alloc``, Härkegård 2002)::

    min  ||W_u (u - u_d)||^2 + gamma ||W_v (B u - v)||^2     subject to  lo <= u <= hi

is written as ``min ||A u - b||^2`` with ``A = [sqrt(gamma) W_v B; W_u]`` and
``b = [sqrt(gamma) W_v v; W_u u_d]``.  From a feasible point and a working
set W (-1: at ``lo``, +1: at ``hi``, 0: free) each iteration solves the
least-squares step ``p`` for the free variables.  If ``u + p`` is feasible it
is taken and the Lagrange multipliers ``W * (A'(b - A u))`` are checked: all
non-negative means optimal, else the bound with the most negative one is
freed.  If ``u + p`` leaves the box, the step is cut at the first bound met
and that bound joins the working set.  With ``W_u`` non-singular the problem
is strictly convex, so this ends at the unique optimum in finitely many
steps; ``iterations`` counts the working-set changes plus one, as in QCAT.

The implementation is ours, vectorised: all demands iterate together, grouped
by their free set, and the least-squares pseudo-inverse of each free set is
computed once and cached.
"""

from __future__ import annotations

import numpy as np

from .._validate import _as_float_array, as_finite_float, as_matrix, as_vector
from ..errors import InputError, ShapeError
from ._core import BoxProblem, group_rows
from .options import WlsOptions

__all__ = ["WlsSetup", "wls_setup", "wls_allocate"]

#: Multipliers above ``-MULTIPLIER_RTOL * scale`` count as non-negative (scale: |A| (|b| + |A| |u|)).
MULTIPLIER_RTOL: float = 1e-12


class WlsSetup:
    """The validated weights of one WLS problem: ``A`` (k+m, m), the fixed part of ``b``, ``gamma``.

    Parameters
    ----------
    prob : BoxProblem
    opts : WlsOptions
    """

    def __init__(self, prob: BoxProblem, opts: WlsOptions) -> None:
        k, m = prob.k, prob.m
        gamma = as_finite_float(opts.gamma, "gamma")
        if gamma <= 0.0:
            raise InputError(f"gamma must be positive; got {gamma:.6g}")
        if isinstance(opts.max_iter, bool) or not isinstance(opts.max_iter, (int, np.integer)) or opts.max_iter < 1:
            raise InputError(f"max_iter must be a positive integer; got {opts.max_iter!r}")
        Wu = _weight_matrix(opts.Wu, m, "Wu")
        if np.linalg.matrix_rank(Wu) < m:
            raise InputError("Wu must be non-singular (every effector weighted); got a rank-deficient matrix")
        Wv = _weight_matrix(opts.Wv, k, "Wv")
        ud = prob.u_ref if opts.ud is None else as_vector(opts.ud, "ud", m)
        sg = np.sqrt(gamma)
        self.gamma = gamma
        self.max_iter = int(opts.max_iter)
        self.A = np.vstack([sg * (Wv @ prob.B), Wu])
        self.Wv_scaled = sg * Wv
        self.b_tail = Wu @ ud
        self.norm_A = float(np.linalg.norm(self.A, 2))

    def rhs(self, v: np.ndarray) -> np.ndarray:
        """``b`` for absolute targets v (n, k): shape (n, k + m)."""
        n = v.shape[0]
        return np.hstack([v @ self.Wv_scaled.T, np.broadcast_to(self.b_tail, (n, self.b_tail.size))])


def _weight_matrix(value: object, size: int, name: str) -> np.ndarray:
    if value is None:
        return np.eye(size)
    arr = np.asarray(value, dtype=float) if not isinstance(value, np.ndarray) else value.astype(float)
    if arr.ndim == 1:
        return np.diag(as_vector(arr, name, size))
    mat = as_matrix(arr, name)
    if mat.shape != (size, size):
        raise ShapeError(f"{name} has shape {mat.shape}; expected ({size}, {size}) or a vector of length {size}")
    return mat


def wls_setup(prob: BoxProblem, opts: WlsOptions) -> WlsSetup:
    """Validate the options ``opts`` against the problem ``prob`` once (reused by every frame of a simulation)."""
    return WlsSetup(prob, opts)


def _start(value: object, n: int, m: int, name: str) -> np.ndarray | None:
    if value is None:
        return None
    arr = np.array(_as_float_array(value, name), dtype=float)
    if arr.ndim == 1:
        arr = np.broadcast_to(as_vector(arr, name, m), (n, m)).copy()
    elif arr.shape != (n, m):
        raise ShapeError(f"{name} has shape {arr.shape}; expected ({m},) or ({n}, {m})")
    elif not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite")
    return arr


def wls_allocate(
    prob: BoxProblem,
    d: np.ndarray,
    setup: WlsSetup,
    *,
    u0: object = None,
    W0: object = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve the WLS problem for every demand.

    Parameters
    ----------
    prob : BoxProblem
    d : ndarray, shape (n, k)
        Demands relative to ``prob.origin``.
    setup : WlsSetup
    u0 : array_like, shape (m,) or (n, m), optional
        Starting points (default the middle of ``[lo, hi]``).
    W0 : array_like of int, shape (m,) or (n, m), optional
        Starting working sets in {-1, 0, 1} (default all free).

    Returns
    -------
    u : ndarray, shape (n, m)
    iterations : ndarray of int, shape (n,)
    W : ndarray of int8, shape (n, m)
        Final working sets.
    converged : ndarray of bool, shape (n,)
        False where ``max_iter`` was reached first.
    """
    lo, hi = prob.lo, prob.hi
    n, m = d.shape[0], prob.m
    A = setup.A
    b = setup.rhs(prob.origin + d)
    u = _start(u0, n, m, "u0")
    u = np.tile((lo + hi) / 2.0, (n, 1)) if u is None else np.clip(u, lo, hi)
    W_start = _start(W0, n, m, "W0")
    if W_start is None:
        W = np.zeros((n, m), dtype=np.int8)
    else:
        if not np.all(np.isin(W_start, (-1.0, 0.0, 1.0))):
            raise InputError("W0 entries must be -1 (at u_min), 0 (free) or +1 (at u_max)")
        W = W_start.astype(np.int8)
    u = np.where(W == -1, lo, np.where(W == 1, hi, u))
    iterations = np.zeros(n, dtype=np.int64)
    done = np.zeros(n, dtype=bool)
    cache: dict[bytes, np.ndarray] = {}
    norm_A = setup.norm_A

    for it in range(1, setup.max_iter + 1):
        rows = np.flatnonzero(~done)
        if rows.size == 0:
            break
        iterations[rows] = it
        ur = u[rows]
        Wr = W[rows]
        free = Wr == 0
        br = b[rows]
        resid = br - ur @ A.T
        p = np.zeros_like(ur)
        for pattern, g in group_rows(free):
            cols = np.flatnonzero(pattern)
            if cols.size == 0:
                continue
            key = pattern.tobytes()
            if key not in cache:
                cache[key] = np.linalg.pinv(A[:, cols])
            p[np.ix_(g, cols)] = resid[g] @ cache[key].T
        u_opt = ur + p
        leaves = free & ((u_opt < lo) | (u_opt > hi))
        feasible = ~np.any(leaves, axis=1)

        fr = np.flatnonzero(feasible)
        if fr.size:
            uf = u_opt[fr]
            lam = Wr[fr] * ((br[fr] - uf @ A.T) @ A)
            scale = norm_A * (np.linalg.norm(br[fr], axis=1) + norm_A * np.linalg.norm(uf, axis=1))
            negative = lam < -MULTIPLIER_RTOL * scale[:, None]
            optimal = ~np.any(negative, axis=1)
            done[rows[fr[optimal]]] = True
            again = np.flatnonzero(~optimal)
            if again.size:
                j = np.argmin(np.where(Wr[fr[again]] != 0, lam[again], np.inf), axis=1)
                Wr[fr[again], j] = 0
            ur[fr] = uf

        ir = np.flatnonzero(~feasible)
        if ir.size:
            pi, ui, fi = p[ir], ur[ir], free[ir]
            with np.errstate(divide="ignore", invalid="ignore"):
                dist = np.where(fi & (pi < 0.0), (lo - ui) / pi, np.where(fi & (pi > 0.0), (hi - ui) / pi, 1.0))
            dist = np.clip(dist, 0.0, 1.0)
            j = np.argmin(dist, axis=1)
            r = np.arange(ir.size)
            alpha = dist[r, j]
            ui = ui + alpha[:, None] * pi
            up = pi[r, j] > 0.0
            ui[r, j] = np.where(up, hi[j], lo[j])
            Wr[ir, j] = np.where(up, 1, -1)
            ur[ir] = np.clip(ui, lo, hi)

        u[rows] = ur
        W[rows] = Wr
    return np.clip(u, lo, hi), iterations, W, done
