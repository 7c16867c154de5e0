"""The one result type of every allocator: :class:`AllocatorResult`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._result import Result

__all__ = ["STATUSES", "AllocatorResult"]

#: Status values: met (error <= tol), unmet, max_iter (an iterative method stopped at its iteration limit),
#: check_failed (the answer failed its recomputed optimality check: WLS's KKT conditions; the ``check_failed`` of
#: the LP backends, :data:`alloc.rays.lp.STATUSES`), failed (no finite command: an LP of "direct" failed, or an
#: allocator's arithmetic overflowed, e.g. WLS with W_v = 1e8 on a 1e299 demand).
STATUSES: tuple[str, ...] = ("met", "unmet", "max_iter", "check_failed", "failed")


@dataclass(frozen=True, repr=False)
class AllocatorResult(Result):
    """Commands for n demands, with what they produce.

    Convention: ``demands`` and ``achieved`` are both relative to the set's
    origin: ``achieved = B u - origin``, so a demand met exactly has
    ``achieved == demand``.

    Attributes
    ----------
    method : str
    u : ndarray, shape (n, m)
        Commands, within the limits of the solve (position limits, or one
        frame's rate-limited bounds).
    achieved : ndarray, shape (n, k)
        ``B u - origin``.
    error : ndarray, shape (n,)
        ``||B u - (origin + demand)||`` (2-norm, moment units).
    status : ndarray of str, shape (n,)
        One of :data:`STATUSES`.
    iterations : ndarray of int, shape (n,)
        Pseudo-inverse solves (pinv family, daisy: groups), working-set
        changes + 1 (wls), 1 (direct).
    active : ndarray of int, shape (n,)
        Active-set size: effectors at a bound (wls: the final working set).
    seconds : float
        Wall time of the whole batch (a timing: under ``"timings"`` in :meth:`to_dict`).
    tol : float
        The moment error below which a demand counts as met.
    """

    method: str
    u: np.ndarray
    achieved: np.ndarray
    error: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    active: np.ndarray
    seconds: float
    tol: float

    @property
    def met(self) -> np.ndarray:
        """Whether each demand was produced within ``tol``, shape (n,)."""
        return self.status == "met"

    _timing_fields = ("seconds",)
    _summary_fields = ("method", "n", "n_met", "tol")

    @property
    def n(self) -> int:
        """Number of demands."""
        return int(self.u.shape[0])

    @property
    def n_met(self) -> int:
        """Number of demands met within ``tol``."""
        return int(np.count_nonzero(self.met))

    def _science(self) -> dict[str, object]:
        return {
            "method": self.method,
            "tol": float(self.tol),
            "n": self.n,
            "n_met": self.n_met,
            "u": self.u,
            "achieved": self.achieved,
            "error": self.error,
            "status": self.status,
            "iterations": self.iterations,
            "active": self.active,
        }
