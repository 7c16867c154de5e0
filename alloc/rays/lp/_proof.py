"""The proof of an answer of the scaled ray LP from the solver's duals, or why there is none.

The scaled LP (:class:`~alloc.rays.lp._scaled_lp.ScaledRayLP`) is::

    maximise t  subject to  G z - t d_hat = c,  -1 <= z <= 1,  t >= 0

Each answer is then *proved*, not trusted (:meth:`RayProof.certify`).  The
solver's row multipliers ``y`` bound ``t`` from above for every feasible point
(weak duality, :func:`scaled_dual_bound`); an answer is proved when it is
primal feasible and meets that bound within :data:`OPTIMALITY_RTOL` (plus a
rounding floor).  In order:

1. the solver's own point, if its residual is within :data:`PRIMAL_RTOL` of
   t (plus a few roundings) -- the usual case for the simplex backends;
2. else the vertex its duals name, computed directly (one small solve with a
   refinement step: exact to rounding) and moved by dual-simplex pivots to
   the optimal one -- interior-point answers,
   and a simplex answer whose feasibility tolerance (1e-9) exceeds the
   distance to the boundary, where the solver's point reaches a wrong facet;
3. else the face its duals name (generators with zero reduced cost free, the
   others at the bound the reduced cost picks), the solver's point moved onto
   it exactly -- degenerate faces (parallel or coplanar generators), where a
   vertex is not unique and the pivots can cycle;
4. else ``t = 0`` when a dual bound proves ``t <= 0`` and the solver's point is
   the origin (an origin on the boundary, or outside it by rounding).

For 2 and 3 the solver's own answer must also lie within :data:`SOLVER_TOL`
of the proved one (feasible, and t that close), else it was not optimal and
the status is ``"check_failed"``, as it is when nothing is proved; the
message says why.  Finally
:func:`~alloc.rays.lp._problem.check_solution` recomputes the residual and
the bounds in the caller's units.  Nothing here imports a solver package.

The rounding floor: the scaled set has unit half-width, so ``eps (2 + t)`` is
one rounding of a residual; origins within about 1e-14 of the set's size
from the boundary are at that floor, as they are for the geometric methods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._tolerances import LEAVE_TOL
from ._problem import OPTIMALITY_RTOL

__all__ = [
    "BOUNDARY_SLACK",
    "FACE_TOL",
    "MAX_PIVOTS",
    "PIVOT_FLOOR",
    "PRIMAL_RTOL",
    "SOLVER_FLOOR",
    "SOLVER_TOL",
    "VERTEX_COND_MAX",
    "VERTEX_FLOOR",
    "ZERO_REDUCED_COST",
    "Proof",
    "RayProof",
    "scaled_dual_bound",
]

#: The solver's own point passes as it stands when its residual ``max|G z - t d_hat - c|`` plus bound
#: violation (scaled units, where the set has unit half-width) is at most this fraction of t plus
#: SOLVER_FLOOR roundings; otherwise the face or vertex its duals name is computed, exactly.
PRIMAL_RTOL: float = 1e-10
#: When the proved answer is a face or vertex computed here, the solver's own point must have a residual
#: of at most SOLVER_TOL and its t must lie within ``SOLVER_TOL * (1 + t)`` of the proved one (scaled
#: units, the set's half-width is 1); a solver answer further off was not optimal and is rejected.
SOLVER_TOL: float = 1e-6
#: Dual-simplex pivots allowed to move from the vertex the solver's duals name to the optimal one
#: (the number of effectors plus this, per direction).
MAX_PIVOTS: int = 8
#: ``|y . G_j|`` below this fraction of ``|y| |G_j|`` is a zero reduced cost (column j lies in the facet).
ZERO_REDUCED_COST: float = 1e-10
#: A vertex whose matrix ``[G_F, -d_hat]`` has ``|M| |M^-1|`` above this is treated as singular.
VERTEX_COND_MAX: float = 1e12

#: The rounding floor (in roundings eps (2 + t)) of the residual and gap of the solver's own point.
SOLVER_FLOOR: float = 4.0
#: Generators with ``|y·G_j| <= FACE_TOL |y| |G_j|`` (the solver's duals) are free on the face they name.
FACE_TOL: float = 1e-7
#: The solver's point counts as the origin itself (for λ = 0 on the boundary) within this residual,
#: in scaled units (the set's half-width is 1; the origin may lie outside by ORIGIN_TOL of its size).
BOUNDARY_SLACK: float = 1e-8
#: The rounding floor (in roundings eps (2 + t)) of the face and vertex the duals name, computed
#: with one refinement step: a point on the wrong face leaves a larger least-squares residual.
VERTEX_FLOOR: float = 16.0
#: A free generator of a vertex beyond its limit by more than this many roundings is pivoted out.
PIVOT_FLOOR: float = 8.0

_EPS = float(np.finfo(np.float64).eps)
# The reductions without numpy's Python-level wrappers (the proof runs once per direction on tiny arrays).
_MAX = np.maximum.reduce
_MIN = np.minimum.reduce
_SUM = np.add.reduce


@dataclass(frozen=True)
class Proof:
    """What :meth:`ScaledRayLP.certify` found for one answer, in scaled units.

    Attributes
    ----------
    z : numpy.ndarray, shape (m,) or None
        The proved effector point in ``[-1, 1]`` (None when nothing was proved).
    t : float
        The proved scale ``t`` (NaN when nothing was proved).
    upper : float
        The dual bound on ``t`` (NaN when nothing was proved).
    how : str
        ``"solver"`` (the solver's own point passed), ``"face"`` (the solver's point
        moved onto the face its duals name), ``"vertex"`` (the vertex its duals
        name, after ``pivots`` dual-simplex pivots), ``"leaving"`` (the direction
        leaves a flat set: ``t = 0``, proved by a normal of the set's span) or
        ``"boundary"`` (``t = 0``: a dual bound proves ``t <= 0`` and the solver's
        point is the origin).
    pivots : int
    why : str or None
        Why the answer is not proved (None when it is).
    """

    z: np.ndarray | None
    t: float
    upper: float
    how: str
    pivots: int = 0
    why: str | None = None


def scaled_dual_bound(G: np.ndarray, c: np.ndarray, d_hat: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """The bound on ``t`` that multipliers ``y`` of the rows ``G z - t d_hat = c`` prove, and its rounding.

    For every feasible (z, t), ``t (y·d_hat) = y·G z - y·c <= sum_j |y·G_j| - y·c``
    (the box is ``[-1, 1]``), so ``t <= (sum_j |y·G_j| - y·c) / (y·d_hat)``
    whenever ``y·d_hat > 0``; ``y`` is turned to make it so (any sign convention
    of a solver's duals works).

    Parameters
    ----------
    G : numpy.ndarray, shape (r, m)
    c, d_hat : numpy.ndarray, shape (r,)
    y : numpy.ndarray, shape (r,)

    Returns
    -------
    bound : float
        ``inf`` when ``y·d_hat`` is zero or ``y`` is not finite (nothing proved).
    rounding : float
        A bound on the floating-point error of ``bound``.
    """
    yd = float(y @ d_hat)
    if yd < 0.0:
        y, yd = -y, -yd
    if not yd > 0.0 or not np.all(np.isfinite(y)):
        return float("inf"), float("inf")
    g = y @ G
    l1 = float(np.abs(y).sum())
    bound = (float(np.abs(g).sum()) - float(y @ c)) / yd
    rounding = 16.0 * (G.shape[1] + G.shape[0] + 2) * _EPS * l1 * (1.0 + float(np.abs(c).max(initial=0.0))) / yd
    return bound, rounding


class RayProof:
    """The steps that prove an answer of the scaled LP (:meth:`certify`), on the data of a :class:`~alloc.rays.lp._scaled_lp.ScaledRayLP`.

    A base of ``ScaledRayLP``, which sets every attribute read here.
    """

    __slots__ = ()

    G: np.ndarray
    c: np.ndarray
    k: int
    m: int
    rank: int
    _Q: np.ndarray | None
    _Gr: np.ndarray
    _cr: np.ndarray
    _colnorm: np.ndarray
    _colnorm_full: np.ndarray
    _live: np.ndarray
    _round: float
    _dual_round: float

    def _passes(
        self, d_hat: np.ndarray, z: np.ndarray, t: float, y: np.ndarray, factor: float, primal_rtol: float
    ) -> tuple[float, float, str | None]:
        """``(t, upper, why)``: does (z, t) with multipliers y pass the proof (why None)?

        ``factor * eps * (2 + t)`` is the rounding floor of the primal residual and of the gap;
        the residual may also be ``primal_rtol * t``.  Written with few numpy calls (it runs for
        every direction) and so that NaN anywhere fails a test.
        """
        G = self.G
        floor = factor * _EPS * (2.0 + abs(t))
        if -floor <= t < 0.0:
            t = 0.0
        if not t >= 0.0:
            return t, math.nan, f"t = {t:.3g} < 0 or not finite"
        violation = max(float(_MAX(z)) - 1.0, -1.0 - float(_MIN(z)), 0.0)
        r = G @ z
        r -= self.c
        r -= t * d_hat
        residual = float(_MAX(np.abs(r))) + violation
        primal_tol = primal_rtol * t + floor
        if not residual <= primal_tol:
            return t, math.nan, (
                f"residual plus bound violation {residual:.3g} exceeds {primal_tol:.3g} (scaled units, set half-width 1)"
            )
        yd = float(y @ d_hat)
        if yd < 0.0:
            y, yd = -y, -yd
        if not yd > 0.0:
            return t, math.nan, "the duals prove no bound (y·d = 0 or not finite)"
        l1 = float(_SUM(np.abs(y)))
        upper = (float(_SUM(np.abs(y @ G))) - float(y @ self.c)) / yd
        rounding = self._dual_round * l1 / yd
        if not upper - t <= OPTIMALITY_RTOL * t + floor + rounding:
            return t, upper, (
                f"not proved optimal: the duals bound t by {upper:.12g}, {upper - t:.3g} above t = {t:.12g}"
            )
        reach = (residual + floor) * l1 / yd  # how far t may exceed the bound: its own infeasibility
        if not t - upper <= reach + rounding:
            return t, upper, f"t = {t:.12g} exceeds the dual bound {upper:.12g} by {t - upper:.3g}"
        return t, upper, None

    def certify(
        self,
        d_hat: np.ndarray,
        z: np.ndarray | None,
        t: float | None,
        y: np.ndarray | None,
    ) -> Proof:
        """Prove a solver's answer optimal, or the face or vertex its duals name, or say why not.

        The steps are those of the module docstring (solver point, vertex with
        dual-simplex pivots, face, boundary).

        Parameters
        ----------
        d_hat : numpy.ndarray, shape (k,)
            The scaled direction the solver was given.
        z : numpy.ndarray, shape (m,), or None
            The solver's point (scaled, nominally in [-1, 1]).
        t : float or None
            The solver's scale.
        y : numpy.ndarray, shape (k,), or None
            The solver's multipliers of the k equality rows (any sign).

        Returns
        -------
        Proof
            ``why`` is None when the returned (z, t) is proved: primal feasible
            (the solver's point to ``PRIMAL_RTOL t`` plus 4 roundings, a computed
            face or vertex to 16 roundings) and the dual bound within
            ``OPTIMALITY_RTOL t`` plus its rounding.
        """
        if z is None or t is None:
            return Proof(None, float("nan"), float("nan"), "solver", why="the solver returned no point")
        z = np.asarray(z, dtype=np.float64)
        t = float(t)
        if z.shape != (self.m,):
            return Proof(None, float("nan"), float("nan"), "solver", why=f"the solver returned z of shape {z.shape}; expected ({self.m},)")
        y = None if y is None else np.asarray(y, dtype=np.float64)
        if y is not None and y.shape != (self.k,):
            y = None
        first_why = "the solver returned no duals"
        if y is not None:
            t_ok, upper, first_why = self._passes(d_hat, z, t, y, SOLVER_FLOOR, PRIMAL_RTOL)
            if first_why is None:
                return Proof(z, t_ok, upper, "solver")
        if y is not None and not np.all(np.isfinite(y)):
            y = None
        proof = self._vertex(d_hat, z, y)
        if proof.why is not None and y is not None:
            face = self._face(d_hat, z, t, y)
            if face is not None and face.why is None:
                proof = face
        if proof.why is not None:
            boundary = self._boundary(d_hat, z, t, y, proof.upper)
            if boundary is not None:
                return boundary
            return Proof(None, math.nan, math.nan, proof.how, proof.pivots, f"{first_why}; {proof.why}")
        # The proof holds; the solver's own answer must be feasible and optimal within its tolerance.
        miss = self._residual(d_hat, z, t) if math.isfinite(t) else math.inf
        off = abs(t - proof.t)
        if not (miss <= SOLVER_TOL and off <= SOLVER_TOL * (1.0 + proof.t)):
            return Proof(
                None, math.nan, proof.upper, proof.how, proof.pivots,
                f"not proved optimal: the solver's t = {t:.12g} (residual {miss:.3g}) is not the optimum "
                f"t = {proof.t:.12g} that its duals prove ({first_why})",
            )
        return proof

    def _residual(self, d_hat: np.ndarray, z: np.ndarray, t: float) -> float:
        """``max|G z - t d_hat - c|`` plus the bound violation of z (scaled units; NaN-safe: NaN gives NaN)."""
        r = self.G @ z
        r -= self.c
        r -= t * d_hat
        return float(_MAX(np.abs(r))) + max(float(_MAX(z)) - 1.0, -1.0 - float(_MIN(z)), 0.0)

    def _face(self, d_hat: np.ndarray, z0: np.ndarray, t0: float, y0: np.ndarray) -> Proof | None:
        """The solver's point moved onto the face its duals name, exactly, then proved with those duals.

        The generators with a zero reduced cost (``|y·G_j| <= FACE_TOL |y| |G_j|``) stay free, the
        others go to the bound their reduced cost picks; the free ones and t get the smallest change
        that solves ``G z - t d_hat = c`` exactly, and any that leaves the box is fixed at its bound.
        Degenerate faces (parallel or coplanar generators) need no pivot here.
        """
        G = self.G
        yd = float(y0 @ d_hat)
        if yd < 0.0:
            y0, yd = -y0, -yd
        if not yd > 0.0 or not math.isfinite(t0) or not np.all(np.isfinite(z0)):
            return None
        g = y0 @ G
        free = np.abs(g) <= FACE_TOL * float(np.linalg.norm(y0)) * self._colnorm_full
        z = np.where(free, np.clip(z0, -1.0, 1.0), np.sign(g))
        t = t0
        for _ in range(int(free.sum()) + 1):
            idx = np.flatnonzero(free)
            A = np.empty((self.k, idx.size + 1))
            A[:, : idx.size] = G[:, idx]
            A[:, idx.size] = -d_hat
            zf, tf = z[idx], t
            for _refine in range(2):
                r = self.c - G @ np.where(free, 0.0, z) - A[:, : idx.size] @ zf + tf * d_hat
                step = np.linalg.lstsq(A, r, rcond=None)[0]
                zf = zf + step[: idx.size]
                tf = tf + float(step[idx.size])
            over = np.abs(zf) - 1.0
            worst = int(np.argmax(over)) if idx.size else -1
            if idx.size == 0 or over[worst] <= PIVOT_FLOOR * _EPS:
                z[idx] = np.clip(zf, -1.0, 1.0)
                t = tf
                break
            j = idx[worst]
            z[j] = math.copysign(1.0, zf[worst])
            free[j] = False
        else:  # pragma: no cover - the loop fixes one generator per pass
            return None
        t, upper, why = self._passes(d_hat, z, t, y0, VERTEX_FLOOR, 0.0)
        return Proof(z if why is None else None, t, upper, "face", 0, why)

    def _boundary(
        self, d_hat: np.ndarray, z0: np.ndarray, t0: float, y0: np.ndarray | None, upper: float
    ) -> Proof | None:
        """``t = 0`` when a dual bound proves ``t <= 0`` up to rounding and the solver's point is the origin.

        The origin on the boundary (or outside it by no more than the set's own
        tolerance, which a rounded ``origin = B u`` often is) leaves no vertex
        with ``t >= 0`` for the directions that point out: λ = 0, as the
        geometric methods say.
        """
        bounds = [upper]
        if y0 is not None:
            bounds.append(scaled_dual_bound(self.G, self.c, d_hat, y0)[0])
        bound = min(b for b in bounds if not math.isnan(b)) if any(not math.isnan(b) for b in bounds) else math.nan
        if not bound <= self._round * _EPS * 2.0:
            return None
        if not (math.isfinite(t0) and abs(t0) <= SOLVER_TOL and np.all(np.isfinite(z0))):
            return None
        z = np.clip(z0, -1.0, 1.0)
        miss = float(np.abs(self.G @ z - self.c).max())
        if not miss <= BOUNDARY_SLACK:
            return None
        return Proof(z, 0.0, max(bound, 0.0), "boundary")

    def _vertex(self, d_hat: np.ndarray, z0: np.ndarray, y0: np.ndarray | None) -> Proof:
        """The optimal vertex, reached from the one ``y0`` (or, without duals, ``z0``) names."""
        Q, Gr, cr = self._Q, self._Gr, self._cr
        r = self.rank
        z_anchor = np.maximum(np.minimum(z0, 1.0), -1.0)
        if not np.isfinite(_SUM(z_anchor)):
            z_anchor = np.where(np.isfinite(z_anchor), z_anchor, 0.0)
        if Q is not None:
            dr = Q.T @ d_hat
            off = d_hat - Q @ dr
            off_norm = float(np.linalg.norm(off))
            if r == 0 or off_norm > LEAVE_TOL * float(np.linalg.norm(d_hat)):
                # Leaves the set's span at once: t = 0, and y = off / |off|^2 (y·d_hat = 1, y ⟂ range G,
                # c in range G) proves t <= 0.
                y = off / (off_norm * off_norm)
                upper, _ = scaled_dual_bound(self.G, self.c, d_hat, y)
                residual = float(np.abs(self.G @ z_anchor - self.c).max())
                if not residual <= SOLVER_TOL:  # the solver's point is a preimage of the origin
                    return Proof(None, float("nan"), float("nan"), "leaving", why=(
                        f"the direction leaves the flat set, but the solver's point misses the origin by {residual:.3g}"
                    ))
                return Proof(z_anchor, 0.0, max(upper, 0.0), "leaving")
            y_start = None if y0 is None else Q.T @ y0
        else:
            dr = d_hat
            y_start = y0
        live = self._live
        colnorm = self._colnorm
        m = self.m
        # Order of preference for the k-1 free generators of the vertex: the smallest reduced costs.
        if y_start is not None and abs(float(y_start @ dr)) > 0.0:
            score = np.abs(y_start @ Gr) / np.where(live, colnorm, 1.0)
        else:
            score = np.abs(z_anchor)  # without duals: the most interior first
        score = np.where(live, score, np.inf)
        order = np.argsort(score, kind="stable")
        n_free = r - 1
        free = order[:n_free]
        vertex = self._inverse(free, dr)
        if vertex is None:
            free = self._greedy(order, dr)
            vertex = None if free is None else self._inverse(free, dr)
            if vertex is None:
                return Proof(None, math.nan, math.nan, "vertex", why="no vertex: the generators and the direction are dependent")
        M, inv = vertex
        max_pivots = m + MAX_PIVOTS
        pivots = 0
        best = math.inf  # the lowest dual bound met so far (every vertex's y is a valid one)
        fixed = ~live  # generators too small to matter keep the solver's value
        zero_tol = ZERO_REDUCED_COST * colnorm
        while True:
            y = -inv[n_free]  # M^T y = -e_last: y ⟂ G_free and y·dr = 1
            g = y @ Gr
            zero = np.abs(g) <= float(np.sqrt(y @ y)) * zero_tol
            z = np.where(zero | fixed, z_anchor, np.sign(g))
            z[free] = 0.0
            rhs = cr - Gr @ z
            sol = inv @ rhs
            sol += inv @ (rhs - M @ sol)  # one refinement step
            alpha = sol[:n_free]
            t = float(sol[n_free])
            best = min(best, float(_SUM(np.abs(g))) - float(y @ cr))  # f(y) with y·dr = 1
            if n_free == 0:
                break
            excess = np.abs(alpha)
            worst = int(np.argmax(excess))
            if excess[worst] - 1.0 <= PIVOT_FLOOR * _EPS:
                break
            if pivots >= max_pivots:
                return Proof(None, math.nan, best, "vertex", pivots, f"no optimal vertex within {max_pivots} pivots")
            # Dual-simplex pivot: free generator `worst` goes to the bound it exceeds; y moves along the
            # edge e (e ⟂ the other free generators, e·dr = 0, sign(e·G_worst) = sign(alpha_worst)),
            # which lowers the bound, until a reduced cost changes sign.
            ge = math.copysign(1.0, alpha[worst]) * (inv[worst] @ Gr)
            blocking = live & ~zero & (g * ge < 0.0)
            blocking[free] = False
            if not blocking.any():
                return Proof(None, math.nan, -math.inf, "vertex", pivots, "the dual is unbounded: the origin is outside the set")
            step = np.full(m, np.inf)
            step[blocking] = -g[blocking] / ge[blocking]
            free = free.copy()
            free[worst] = int(np.argmin(step))
            pivots += 1
            vertex = self._inverse(free, dr)
            if vertex is None:
                return Proof(None, math.nan, best, "vertex", pivots, "the vertex matrix became singular")
            M, inv = vertex
        z[free] = np.maximum(np.minimum(alpha, 1.0), -1.0)
        y_full = y if Q is None else Q @ y
        t, upper, why = self._passes(d_hat, z, t, y_full, VERTEX_FLOOR, 0.0)
        if why is not None:
            return Proof(None, math.nan, min(best, upper) if math.isfinite(upper) else best, "vertex", pivots,
                         f"the vertex is not proved: {why}")
        return Proof(z, t, upper, "vertex", pivots)

    def _inverse(self, free: np.ndarray, dr: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The vertex matrix ``M = [G_free, -dr]`` and its inverse, or None if M is (nearly) singular."""
        if not self._live[free].all():
            return None
        M = np.empty((self.rank, self.rank))
        M[:, : free.size] = self._Gr[:, free]
        M[:, free.size] = -dr
        try:
            inv = np.linalg.inv(M)
        except np.linalg.LinAlgError:
            return None
        if not float(_MAX(_SUM(np.abs(M), axis=0))) * float(_MAX(_SUM(np.abs(inv), axis=0))) <= VERTEX_COND_MAX:
            return None
        return M, inv

    def _greedy(self, order: np.ndarray, dr: np.ndarray) -> np.ndarray | None:
        """The first ``rank - 1`` generators in ``order`` independent of each other and of ``dr``."""
        r = self.rank
        basis = [dr / float(np.linalg.norm(dr))]
        chosen: list[int] = []
        for j in order:
            if not self._live[j]:
                continue
            v = self._Gr[:, j].copy()
            for _ in range(2):
                for b in basis:
                    v -= float(b @ v) * b
            norm = float(np.linalg.norm(v))
            if norm > 1e-6 * self._colnorm[j]:
                chosen.append(int(j))
                basis.append(v / norm)
                if len(chosen) == r - 1:
                    return np.array(chosen, dtype=np.intp)
        return None
