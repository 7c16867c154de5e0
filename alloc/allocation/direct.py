"""Direct allocation (Durham 1993): a demanded moment in, effector commands out.

For a demand d (relative to the set's origin) the ray ``origin + λ d`` meets
the boundary at λ(d).  If λ >= 1 the demand is attainable and is produced
exactly; otherwise the largest attainable moment in the same direction,
``origin + λ d``, is produced.  The commands are

    u = u_o + (u_b - u_o) / max(λ, 1),

with ``u_b`` the commands at the boundary point and ``u_o`` commands that
produce the origin; this is a convex combination of two admissible command
vectors, so u stays within its limits.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._result import Result
from .._validate import as_points
from ..errors import InputError, UnknownMethodError
from ..geometry import zonotope as zt
from ..geometry.ams import AttainableMomentSet
from ..rays import hrep_scale, lp, solve_rays

__all__ = ["DIRECT_SOLVERS", "FORMER_SOLVER_NAMES", "AllocationResult", "check_direct_solver", "direct_allocation", "resolve_direct_solver"]

#: The solvers of direct allocation, named as :mod:`alloc.rays` names its methods: ``"auto"`` (the default:
#: ``"hrep"`` when the set's facets were built, else ``"lp:highs"``), ``"hrep"`` (the closed form on the
#: bounding facet) and every LP method.
DIRECT_SOLVERS: tuple[str, ...] = ("auto", "hrep") + lp.LP_METHODS

#: The name ``"hrep"`` had before the solvers took the ray methods' names; still accepted (with a DeprecationWarning
#: in the library; the command line maps it silently).
FORMER_SOLVER_NAMES: dict[str, str] = {"geometric": "hrep"}


@dataclass(frozen=True, repr=False)
class AllocationResult(Result):
    """Result of :func:`direct_allocation` for n demands.

    Attributes
    ----------
    u : ndarray, shape (n, m)
        Effector commands, within ``[u_min, u_max]``.
    scale : ndarray, shape (n,)
        Boundary scale λ of each demand's ray (>= 1: attainable; ``inf`` for
        a zero demand; NaN where an LP failed).
    achieved : ndarray, shape (n, k)
        ``min(λ, 1) d``: the moment produced, relative to the set's origin
        (``B u - origin``), as in every allocator's result
        (:class:`~alloc.allocation.result.AllocatorResult`).
    status : ndarray of str, shape (n,)
        ``"optimal"`` (the solve succeeded, whether or not the demand was
        attainable) or the LP's failure status; :attr:`outcome` tells
        attainable and scaled-back demands apart.
    residual : ndarray, shape (n,)
        ``max |B u - (origin + achieved)|`` per demand, recomputed after the solve.
    """

    _summary_fields = ("n", "n_attainable")

    u: np.ndarray
    scale: np.ndarray
    achieved: np.ndarray
    status: np.ndarray
    residual: np.ndarray

    @property
    def n(self) -> int:
        """Number of demands."""
        return int(self.scale.shape[0])

    @property
    def n_attainable(self) -> int:
        """Number of demands produced exactly (λ >= 1)."""
        return int(np.count_nonzero(self.attainable))

    @property
    def attainable(self) -> np.ndarray:
        """Whether each demand is produced exactly (λ >= 1), shape (n,)."""
        return self.scale >= 1.0

    @property
    def outcome(self) -> np.ndarray:
        """What happened to each demand, shape (n,), str.

        ``"optimal"``: inside the AMS (λ >= 1, or a zero demand), produced
        exactly.  ``"scaled"``: outside the AMS, so the boundary point
        ``origin + λ d`` along it was produced instead (λ < 1 the factor it
        was scaled back by).  Otherwise the LP's failure status, as in
        :attr:`status`.
        """
        out = np.asarray(self.status).astype(object)
        out[(out == "optimal") & (self.scale < 1.0)] = "scaled"
        return out.astype(str)


def _to_commands(ams: AttainableMomentSet, s: np.ndarray) -> np.ndarray:
    """Effector commands from generator coordinates s in [-1, 1], shape (n, m)."""
    mid = (ams.u_min + ams.u_max) / 2.0
    half = (ams.u_max - ams.u_min) / 2.0
    return np.clip(mid + half * s, ams.u_min, ams.u_max)


def _geometric(ams: AttainableMomentSet, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """λ, boundary commands u_b and origin commands u_o from the facets (no LP)."""
    n = d.shape[0]
    Q = ams.basis
    Gr = Q.T @ ams.generators
    cr = Q.T @ (ams.centre - ams.origin)

    def origin_commands() -> np.ndarray:
        if ams.rank == 0:
            return np.zeros(ams.m)
        return zt.allocate_in_zonotope(Gr, cr, np.zeros((1, ams.rank)))[0]

    s_o = ams.derived("origin_allocation", origin_commands)
    scale, facet = hrep_scale(ams, d)
    s_b = np.tile(s_o, (n, 1))
    hit = facet >= 0
    if np.any(hit):
        points = (d[hit] @ Q) * scale[hit, None]
        s_b[hit] = zt.allocate_on_facets(Gr, cr, ams.facets, facet[hit], points)
    return scale, _to_commands(ams, s_b), _to_commands(ams, s_o[None, :])[0]


class _Ray(NamedTuple):
    """One ray's answer: λ, the commands at the boundary point and the status."""

    scale: float
    u: np.ndarray
    status: str


def _linear_program(
    ams: AttainableMomentSet, d: np.ndarray, method: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """λ, boundary commands, origin commands and status from one LP per demand (the rays' own loop, :func:`~alloc.rays.solve_rays`)."""
    n = d.shape[0]
    # Then ±e_1: the origin lies between their boundary points (its commands, below).
    e1 = np.zeros(ams.k)
    e1[0] = 1.0
    res = solve_rays(ams, np.vstack([d, e1, -e1]), method=method)
    scale, u_b, status = res.scale[:n], res.u[:n], res.status[:n]
    plus, minus = (_Ray(float(res.scale[i]), res.u[i], str(res.status[i])) for i in (n, n + 1))
    if plus.status != "optimal" or minus.status != "optimal":
        raise InputError(f"method {method!r} could not allocate the origin ({plus.status}, {minus.status})")
    total = plus.scale + minus.scale
    u_o = plus.u if total == 0.0 else (minus.scale * plus.u + plus.scale * minus.u) / total
    return scale, u_b, u_o, status


#: Demands handled at once by :func:`direct_allocation` (more are split into blocks of this many).
ALLOCATION_CHUNK = 65_536


def check_direct_solver(solver: object) -> str:
    """``solver`` if it names a solver of direct allocation (:data:`DIRECT_SOLVERS`), else :class:`UnknownMethodError`.

    The former name ``"geometric"`` gives ``"hrep"`` with a :class:`DeprecationWarning`.
    """
    if isinstance(solver, str) and solver in FORMER_SOLVER_NAMES:
        new = FORMER_SOLVER_NAMES[solver]
        warnings.warn(f"the direct-allocation solver {solver!r} is now called {new!r}, as alloc.rays names it",
                      DeprecationWarning, stacklevel=3)
        return new
    if not isinstance(solver, str) or solver not in DIRECT_SOLVERS:
        raise UnknownMethodError(f"unknown direct-allocation solver {solver!r}; expected one of: {', '.join(DIRECT_SOLVERS)}")
    return solver


def resolve_direct_solver(ams: AttainableMomentSet, solver: str) -> str:
    """The solver that runs for ``ams``: ``solver``, or for ``"auto"`` ``"hrep"`` when the set's facets exist, else
    ``"lp:highs"``."""
    solver = check_direct_solver(solver)
    if solver == "auto":
        return "hrep" if ams.facets_available else "lp:highs"
    return solver


def direct_allocation(ams: AttainableMomentSet, demands: object, *, solver: str = "auto") -> AllocationResult:
    """Direct allocation of each demand, relative to ``ams.origin``.

    Parameters
    ----------
    ams : AttainableMomentSet
    demands : array_like, shape (n, k) or (k,)
        Demanded moments relative to the origin (e.g. deviations from hover).
        A zero row demands the origin itself.
    solver : str
        How each ray is solved, named as :mod:`alloc.rays` names its methods
        (``method`` in this package is the allocator, as in
        :func:`~alloc.allocation.allocate`).  ``"auto"`` (default): ``"hrep"``
        when the set's facets were built
        (:attr:`AttainableMomentSet.facets_available`), else ``"lp:highs"``.
        ``"hrep"``: the bounding facet of each ray gives the commands in
        closed form; effectors outside the facet's generator subset sit at the
        limit given by ``sign(n . g_j)``, the others are solved for.  Or any LP
        method of :data:`alloc.rays.ALL_METHODS` (:data:`DIRECT_SOLVERS`).

    Returns
    -------
    AllocationResult
    """
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    method = resolve_direct_solver(ams, solver)
    d = as_points(demands, ams.k, "demands")
    n = d.shape[0]
    if n > ALLOCATION_CHUNK:  # bounded memory: the per-demand work arrays are (chunk x facets)
        parts = [direct_allocation(ams, d[i:i + ALLOCATION_CHUNK], solver=method) for i in range(0, n, ALLOCATION_CHUNK)]
        return AllocationResult(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("u", "scale", "achieved", "status", "residual")))
    size = np.max(np.abs(d), axis=1)
    zero = size == 0.0
    safe = np.where(zero[:, None], np.eye(ams.k)[0], d)  # any direction; the answer is overridden below
    # Each ray is solved for its demand divided by a power of two near its size: exact, and no product can
    # overflow however large the demand (λ scales back exactly).
    power = np.exp2(np.floor(np.log2(np.where(zero, 1.0, size))))
    unit = safe / power[:, None]
    if method == "hrep":
        scale, u_b, u_o = _geometric(ams, unit)
        status = np.full(n, "optimal")
    else:
        scale, u_b, u_o, status = _linear_program(ams, unit, method)
    with np.errstate(over="ignore"):  # a demand of 1e-300 has a λ beyond float64: inf, as for a zero demand
        scale = np.where(zero, np.inf, scale / power)
    weight = 1.0 / np.maximum(scale, 1.0)
    u = u_o + (u_b - u_o) * weight[:, None]
    ok = status == "optimal"
    u[~ok] = np.nan
    u = np.where(np.isnan(u), np.nan, np.clip(u, ams.u_min, ams.u_max))
    achieved = d * np.where(zero, 0.0, np.minimum(scale, 1.0))[:, None]
    residual = np.max(np.abs(u @ ams.B.T - (ams.origin + achieved)), axis=1)
    return AllocationResult(u, scale, achieved, status, residual)
