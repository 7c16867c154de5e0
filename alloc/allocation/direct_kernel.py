"""Direct allocation as one of the allocators of :func:`alloc.allocation.allocate` (the kernel of ``"direct"``).

Source: Durham, "Constrained control allocation", JGCD 16(4), 1993; the
answer is :func:`alloc.allocation.direct_allocation`'s (by the AMS facets or
an LP).  Within rate-limited bounds the command is allocated within the
position limits and then clipped, as QCAT's ``alloc_sim`` does.
"""

from __future__ import annotations

import numpy as np

from ..geometry.ams import AttainableMomentSet
from ._core import Kernel, Solved, count_at_limits
from .direct import direct_allocation

__all__ = ["DirectKernel"]


class DirectKernel(Kernel):
    """``"direct"``: :func:`alloc.allocation.direct_allocation` with ``options.solver``.

    Building it checks the solver name (:class:`~alloc.errors.UnknownMethodError`)
    and computes the commands that produce the origin, the answer of a demand
    whose LP fails (flag ``"failed"``).

    Parameters
    ----------
    ams : AttainableMomentSet
    options : DirectOptions
    """

    def __init__(self, ams: AttainableMomentSet, options: object) -> None:
        super().__init__(ams, options)
        self._u_origin = direct_allocation(ams, np.zeros((1, ams.k)), solver=options.solver).u[0]

    @property
    def u_ref(self) -> np.ndarray:
        """The commands that produce the origin, shape (m,)."""
        return self._u_origin

    def solve(
        self, d: np.ndarray, lo: np.ndarray, hi: np.ndarray, u0: object = None, W0: object = None
    ) -> Solved:
        """Direct allocation of ``d`` (n, k) within the position limits, clipped to ``[lo, hi]``; ``u0``/``W0`` are not used."""
        n = d.shape[0]
        res = direct_allocation(self.ams, d, solver=self.options.solver)
        failed = (res.status != "optimal") | np.any(np.isnan(res.u), axis=1)
        u = np.where(failed[:, None], self.u_ref, np.nan_to_num(res.u))
        u = np.clip(u, lo, hi)
        flag = np.full(n, "", dtype=object)
        flag[failed] = "failed"
        return Solved(u, np.ones(n, dtype=np.int64), count_at_limits(u, lo, hi), flag, None)
