"""Ray LP answers from an origin on the boundary of the set: solved exactly, certified, or refused.

The duals prove an LP answer optimal to rounding (:meth:`~._proof.RayProof.certify`),
but from an origin on a vertex, edge or facet of the set rounding is not
small: a direction along a face through the origin is pushed by the solver's
feasibility tolerance (1e-9) to either side of it, and λ jumps between 0 and
the far side of the set; with columns of very different sizes a simplex
solver even calls the feasible LP infeasible.  So (:meth:`BoundaryReview.review`):

* a small full-dimensional set (:func:`~alloc.rays.exact.exact_rays`) whose
  origin is within :data:`~alloc.rays.exact.NEAR_BOUNDARY` of its boundary
  (decided exactly, once per set): λ is computed in exact rational
  arithmetic; an answer off it by more than the method's tolerance
  (:func:`~alloc.rays.exact.within_tolerance`), or any status but
  ``"unbounded"``, is replaced by the exact λ, with the effector commands of
  the attainable point nearest ``origin + λ d`` (one LP), checked as every
  answer is (:func:`~._problem.check_solution`);
* any other set: λ = 0 (and ``"infeasible"``, the origin being in the set)
  is accepted only with a certificate that the direction leaves the set at
  the origin -- multipliers ``y`` of a face through the origin that the
  direction faces beyond rounding, found by one LP
  (:meth:`BoundaryReview.leaving_bound`), which bound λ by at most the
  rounding floor ``ROUNDING_FLOOR size / |d|``; otherwise the status is
  ``"check_failed"``.  Positive proved answers stand as they are.

An origin deep inside a small set costs nothing per direction, nor does a
positive answer on a large one.
"""

from __future__ import annotations

import math

import numpy as np

from ..exact import ROUNDING_FLOOR, ExactRays, exact_near_boundary, within_tolerance
from ..methods import EXACT_TOL
from ._problem import LPSolution, RayProblem, SetData, check_solution, failed_solution
from ._scaled_lp import ScaledRayLP

__all__ = ["BoundaryReview", "nearest_attainable", "set_size"]

_EPS = float(np.finfo(np.float64).eps)


def set_size(ams: SetData) -> float:
    """The set's length scale: ``ams.size`` when it has one, else the same formula (generator lengths or centre)."""
    size = getattr(ams, "size", None)
    if isinstance(size, float):
        return size
    B = np.asarray(ams.B, dtype=float)
    lo, hi = np.asarray(ams.u_min, dtype=float), np.asarray(ams.u_max, dtype=float)
    gens = B * ((hi - lo) / 2.0)
    centre = B @ ((hi + lo) / 2.0)
    return float(max(np.sum(np.linalg.norm(gens, axis=0)), np.max(np.abs(centre), initial=0.0), 1e-300))


class BoundaryReview:
    """The review of one set's LP answers when its origin is on the boundary (see the module docstring).

    Parameters
    ----------
    problem : RayProblem
    lp : ScaledRayLP
    ams : SetData
        The set the backend was built from (its ``size`` and, for an
        :class:`~alloc.geometry.ams.AttainableMomentSet`, its cache of derived
        quantities are used).

    Notes
    -----
    Nothing is computed until the first answer: then the exact facets of a
    small set (and whether its origin is near the boundary), once per set.
    """

    def __init__(self, problem: RayProblem, lp: ScaledRayLP, ams: SetData) -> None:
        self._p = problem
        self._lp = lp
        self._ams = ams
        self._size = set_size(ams)
        self._state: tuple[ExactRays | None] | None = None

    def _exact(self) -> ExactRays | None:
        p = self._p
        return exact_near_boundary(self._ams, p.B, p.u_min, p.u_max, p.origin, self._size)

    @property
    def exact(self) -> ExactRays | None:
        """The exact solver of this set (built on first use), or None when the set is large or flat or its origin is not near the boundary."""
        if self._state is None:
            self._state = (self._exact(),)
        return self._state[0]

    def leaving_bound(self, d_hat: np.ndarray) -> float:
        """The smallest bound on ``t`` that multipliers of a face through the origin prove (scaled units; inf if none).

        One LP finds ``y`` maximising ``y·d_hat`` with ``|y_i| <= 1`` and
        ``Σ_j |y·G_j| - y·c <= 0`` (``y`` is the normal of a face of the set
        through the origin, or the origin is outside beyond it); then
        ``t <= (Σ_j |y·G_j| - y·c + rounding) / (y·d_hat)`` for every feasible
        point, recomputed here from ``y``.
        """
        from scipy.optimize import linprog

        lp = self._lp
        k, m = lp.k, lp.m
        G, c = lp.G, lp.c
        # variables (y, w): max d_hat·y  s.t.  ±G_j·y - w_j <= 0,  Σ w - c·y <= 0,  -1 <= y <= 1,  w >= 0
        cost = np.concatenate([-d_hat, np.zeros(m)])
        eye = np.eye(m)
        A_ub = np.vstack([
            np.hstack([G.T, -eye]),
            np.hstack([-G.T, -eye]),
            np.concatenate([-c, np.ones(m)])[None, :],
        ])
        res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(2 * m + 1), bounds=[(-1.0, 1.0)] * k + [(0.0, None)] * m,
                      method="highs")
        if res.status != 0:
            return math.inf
        y = np.asarray(res.x[:k])
        best = self._bound(y, d_hat)
        # The LP's y is the face's normal only to its tolerance: made exactly normal to the generators it
        # (nearly) contains, it proves the tight bound when the origin lies on that face.
        gy = np.abs(y @ G)
        on_face = gy <= 1e-7 * float(np.linalg.norm(y)) * np.linalg.norm(G, axis=0)
        if on_face.any():
            Q, _ = np.linalg.qr(G[:, on_face])
            rank = int(np.linalg.matrix_rank(G[:, on_face]))
            if rank < k:
                Q = Q[:, :rank]
                y = y - Q @ (Q.T @ y)
                best = min(best, self._bound(y, d_hat))
        return best

    def _bound(self, y: np.ndarray, d_hat: np.ndarray) -> float:
        """``(Σ_j |y·G_j| - y·c + rounding) / (y·d_hat)``, the bound on ``t`` that ``y`` proves (inf unless ``y·d_hat > 0``)."""
        lp = self._lp
        k, m = lp.k, lp.m
        yd = float(y @ d_hat)
        l1 = float(np.abs(y).sum())
        # y·d_hat must be positive beyond its own rounding (d_hat is exact: powers of two)
        if not (yd > 4.0 * k * _EPS * l1 and np.all(np.isfinite(y))):
            return math.inf
        f = float(np.abs(y @ lp.G).sum()) - float(y @ lp.c)
        rounding = 16.0 * (m + k + 2) * _EPS * l1 * (1.0 + float(np.abs(lp.c).max(initial=0.0)))
        return (f + rounding) / yd

    def review(self, d: np.ndarray, d_hat: np.ndarray, sol: LPSolution) -> LPSolution:
        """``sol``, or the exact answer, or λ = 0 certified, or ``"check_failed"`` (see the module docstring).

        Parameters
        ----------
        d : numpy.ndarray, shape (k,)
            The direction, in the caller's units.
        d_hat : numpy.ndarray, shape (k,)
            The scaled direction the solver was given.
        sol : LPSolution
            The checked answer of the backend.
        """
        if sol.status not in ("optimal", "infeasible", "check_failed", "failed"):
            return sol  # an unbounded LP keeps its status
        exact = self.exact
        p = self._p
        said = f"the solver said {sol.status}" + (f" λ = {sol.scale:.12g}" if sol.status == "optimal" else f": {sol.message}")
        if exact is not None:
            lam = exact.scale(d)
            d_norm = np.array([float(np.linalg.norm(d))])
            if sol.status == "optimal" and within_tolerance(np.array([sol.scale]), np.array([lam]), self._size, d_norm, EXACT_TOL)[0]:
                return sol
            if not math.isfinite(lam):
                return failed_solution(p, "check_failed", f"origin on the boundary; no facet bounds the direction ({said})")
            u, _ = nearest_attainable(p, p.origin + lam * d)
            return check_solution(p, d, u, lam, "optimal",
                                  f"origin on the boundary: λ re-solved in exact arithmetic ({said})", upper_bound=lam)
        if sol.status in ("check_failed", "failed") or (sol.status == "optimal" and sol.scale > 0.0):
            return sol
        s_d = self._lp.scale_direction(d)[1]
        bound = self.leaving_bound(d_hat) / s_d  # on λ, in units of d
        floor = ROUNDING_FLOOR * self._size / float(np.linalg.norm(d))
        if bound <= floor:
            u = sol.u if sol.status == "optimal" else nearest_attainable(p)[0]
            return check_solution(p, d, u, 0.0, "optimal", f"origin on the boundary: λ = 0, a face through the origin "
                                  f"faces the direction (λ <= {max(bound, 0.0):.3g}; {said})", upper_bound=max(bound, 0.0))
        why = ("no face through the origin faces it" if not math.isfinite(bound)
               else f"a face through it bounds λ by {bound:.3g} only, above the rounding floor {floor:.3g}")
        return failed_solution(p, "check_failed", f"origin on the boundary and λ = 0 is not proved: {why} ({said})")


def nearest_attainable(p: RayProblem, target: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """The box point u whose B u is nearest ``target`` (default the origin; max-norm, one LP) and that distance relative to the set's size.

    Parameters
    ----------
    p : RayProblem
    target : numpy.ndarray, shape (k,), optional
        The point, in the caller's units.

    Returns
    -------
    u : numpy.ndarray, shape (m,)
        NaN-filled when the LP failed.
    gap : float
        ``max|B u - target| / scale_ref`` (inf when the LP failed).
    """
    from scipy.optimize import linprog

    k, m = p.k, p.m
    scale = p.scale_ref
    # min s  s.t.  -s <= (B u - target)_i / scale <= s,  u_min <= u <= u_max
    c = np.zeros(m + 1)
    c[-1] = 1.0
    Bs = p.B / scale
    o = (p.origin if target is None else target) / scale
    A = np.vstack([np.hstack([Bs, -np.ones((k, 1))]), np.hstack([-Bs, -np.ones((k, 1))])])
    b = np.concatenate([o, -o])
    res = linprog(c, A_ub=A, b_ub=b, bounds=[*zip(p.u_min, p.u_max), (0, None)], method="highs")
    if res.status != 0:
        return np.full(m, np.nan), float("inf")
    return np.clip(res.x[:m], p.u_min, p.u_max), float(res.x[-1])
