"""The equilibrated ray LP that every backend solves, and the exact map of its answers back.

The ray LP (eq. 5 of Zhang et al. 2021) of a set ``{B u : u_min <= u <= u_max}``
seen from ``origin`` along a direction ``d`` is::

    maximise lam  subject to  B u - lam d = origin,  u_min <= u <= u_max,  lam >= 0

No backend sees it in these units.  :class:`ScaledRayLP` equilibrates it once
per set, and every backend solves the same scaled LP::

    maximise t  subject to  G z - t d_hat = c,  -1 <= z <= 1,  t >= 0

    u = mid + half * z                     mid, half = (u_max + u_min) / 2, (u_max - u_min) / 2
    G = diag(w) B diag(half)               w_i a power of two, sum_j |G_ij| in [1/2, 1)
    c = w * (origin - B mid)               (projected onto range(G) when the set is flat)
    d_hat = w * d / s_d,  lam = t / s_d    s_d a power of two, max |d_hat| in [1/2, 1)

so the set has unit half-width along every row, the box is the unit box and the
direction has unit size, whatever the magnitudes of B, the limits and d
(1e-12 ... 1e12).  The powers of two make the row and direction scalings exact:
λ is mapped back without rounding.

Each answer of the scaled LP is proved before it is mapped back
(:class:`~alloc.rays.lp._proof.RayProof`, whose steps :class:`ScaledRayLP`
carries as :meth:`~alloc.rays.lp._proof.RayProof.certify`).
"""

from __future__ import annotations

import math

import numpy as np

from ..._tolerances import RANK_TOL
from ._problem import RayProblem
from ._proof import RayProof

__all__ = ["ROW_FLOOR", "ScaledRayLP"]

#: Rows of ``B diag(half)`` smaller than this fraction of the largest are scaled like the largest.
ROW_FLOOR: float = 1e-12

_EPS = float(np.finfo(np.float64).eps)
_MAX = np.maximum.reduce


def _power_of_two_above(x: np.ndarray | float) -> np.ndarray | float:
    """The power of two ``p`` with ``x / p`` in [1/2, 1) (``x > 0``), exactly."""
    _, e = np.frexp(x)
    return np.ldexp(1.0, e)


class ScaledRayLP(RayProof):
    """The equilibrated ray LP of one set, which every backend solves, and the proof of its answers.

    ``maximise t  s.t.  G z - t d_hat = c,  -1 <= z <= 1,  t >= 0`` with
    ``u = mid + half z``, ``G = diag(w) B diag(half)``, ``c = w (origin - B mid)``,
    ``d_hat = w d / s_d`` and ``lam = t / s_d`` (see the module docstring).

    Parameters
    ----------
    problem : RayProblem

    Attributes
    ----------
    G : numpy.ndarray, shape (k, m)
        Read-only; every row has 1-norm in [1/2, 1) (rows of zeros stay zero).
    c : numpy.ndarray, shape (k,)
        Read-only; ``|c_i| <= sum_j |G_ij|`` when the origin is inside.  For a
        flat set its part outside range(G) (at most the origin tolerance) is
        dropped, as the geometric methods do.
    row_weight : numpy.ndarray, shape (k,)
        ``w``, powers of two.
    mid, half : numpy.ndarray, shape (m,)
    rank : int
        Dimension of range(G); ``rank < k`` means the set is flat.
    k, m : int
    """

    __slots__ = (
        "G",
        "_Gr",
        "_Q",
        "_colnorm",
        "_colnorm_full",
        "_cr",
        "_dual_round",
        "_live",
        "_round",
        "c",
        "half",
        "k",
        "m",
        "mid",
        "rank",
        "row_weight",
        "u_max",
        "u_min",
    )

    def __init__(self, problem: RayProblem) -> None:
        B, lo, hi = problem.B, problem.u_min, problem.u_max
        k, m = problem.k, problem.m
        mid = 0.5 * (lo + hi)
        half = 0.5 * (hi - lo)
        G0 = B * half
        c0 = problem.origin - B @ mid
        size = np.abs(G0).sum(axis=1)
        top = float(size.max(initial=0.0))
        if top > 0.0 and math.isfinite(top):
            size = np.maximum(size, ROW_FLOOR * top)
            w = 1.0 / _power_of_two_above(size)
        else:
            w = np.ones(k)
        G = G0 * w[:, None]
        c = c0 * w
        if G.any():
            U, s, _ = np.linalg.svd(G, full_matrices=False)
            rank = int(np.sum(s > RANK_TOL * s[0]))
        else:
            U, rank = np.zeros((k, 0)), 0
        if rank < k:
            Q = np.ascontiguousarray(U[:, :rank])
            cr = Q.T @ c
            c = Q @ cr
            Gr = Q.T @ G
        else:
            Q, cr, Gr = None, c, G
        for arr in (G, c, w, mid, half):
            arr.flags.writeable = False
        self.k, self.m = k, m
        self.G, self.c, self.row_weight, self.mid, self.half = G, c, w, mid, half
        self.u_min, self.u_max = lo, hi
        self.rank = rank
        self._Q, self._Gr, self._cr = Q, np.ascontiguousarray(Gr), cr
        colnorm = np.sqrt(np.einsum("ij,ij->j", Gr, Gr)) if rank else np.zeros(m)
        self._colnorm = colnorm
        self._colnorm_full = np.sqrt(np.einsum("ij,ij->j", G, G))
        self._live = colnorm > RANK_TOL * float(colnorm.max(initial=0.0)) if rank else np.zeros(m, dtype=bool)
        self._round = 16.0 * (m + k + 2)
        # rounding of the dual bound per unit of |y|_1 / (y·d_hat) (as in scaled_dual_bound)
        self._dual_round = 16.0 * (m + k + 2) * _EPS * (1.0 + float(np.abs(c).max(initial=0.0)))

    # -------------------------------------------------------------- mapping
    def scale_direction(self, d: np.ndarray) -> tuple[np.ndarray, float]:
        """``(d_hat, s_d)`` with ``d_hat = w d / s_d``, ``max|d_hat|`` in [1/2, 1) and ``lam = t / s_d``.

        Parameters
        ----------
        d : numpy.ndarray, shape (k,)
            Finite and non-zero, in the caller's units.
        """
        wd = self.row_weight * d
        _, e = math.frexp(float(_MAX(np.abs(wd))))
        s_d = math.ldexp(1.0, e)
        return wd * (1.0 / s_d), s_d

    def to_original(self, z: np.ndarray, t: float, s_d: float) -> tuple[np.ndarray, float]:
        """``(u, lam)`` in the caller's units from a scaled answer (u clipped to the limits, ``lam = t / s_d``)."""
        u = self.half * z
        u += self.mid
        return np.minimum(np.maximum(u, self.u_min, out=u), self.u_max, out=u), t / s_d
