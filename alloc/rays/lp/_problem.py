"""The ray LP in the caller's units: the set's data, one direction's answer and its check.

The ray LP (eq. 5 of Zhang et al. 2021) of a set ``{B u : u_min <= u <= u_max}``
seen from ``origin`` along a direction ``d`` is::

    maximise lam  subject to  B u - lam d = origin,  u_min <= u <= u_max,  lam >= 0

:class:`RayProblem` holds that data, copied once, with the tolerances of the
check; :class:`LPSolution` is the answer for one direction.  Every backend
solves the scaled form of the LP and proves its answer there
(:class:`~alloc.rays.lp._scaled_lp.ScaledRayLP`); :func:`check_solution` then
recomputes the residual and the bounds in these units, and :func:`dual_bound`
is the bound on λ that multipliers of the rows prove here.  Nothing here
imports a solver package.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ...errors import ShapeError

__all__ = [
    "CHECK_RTOL",
    "LAM_CLAMP",
    "OPTIMALITY_RTOL",
    "STATUSES",
    "LPSolution",
    "RayProblem",
    "SetData",
    "as_direction",
    "check_solution",
    "dual_bound",
    "failed_solution",
    "optimality_gap_failure",
]

#: The statuses an :class:`LPSolution` can carry.
STATUSES: tuple[str, ...] = ("optimal", "infeasible", "unbounded", "failed", "check_failed")

#: Relative tolerance of the post-solve check in the caller's units (residual and bound violation).
CHECK_RTOL: float = 1e-7
#: A proved answer: the dual bound exceeds t by at most this fraction of t (plus the rounding floor).
OPTIMALITY_RTOL: float = 1e-9

#: Negative ``lam`` with ``|lam d|`` below ``LAM_CLAMP * scale_ref`` is solver noise and is clamped to 0.
LAM_CLAMP: float = 1e-9

_EPS = float(np.finfo(np.float64).eps)
# The reduction without numpy's Python-level wrapper (the check runs once per direction on tiny arrays).
_MAX = np.maximum.reduce


@dataclass(frozen=True)
class LPSolution:
    """The answer of one ray LP.

    Attributes
    ----------
    scale : float
        ``lam``, the boundary scale: ``origin + scale * d`` is on the boundary of
        the set, in units of the length of the direction ``d`` that was passed.
        NaN unless ``status == "optimal"``.
    u : numpy.ndarray, shape (m,)
        The effector commands that reach the boundary point; NaN-filled unless
        ``status == "optimal"``.
    status : str
        One of ``"optimal"``, ``"infeasible"``, ``"unbounded"``, ``"failed"``
        (solver error or any other solver status) or ``"check_failed"`` (the
        solver said optimal but its answer was not proved: infeasible, or
        not optimal, or not within :data:`SOLVER_TOL` of the proved optimum;
        the message says which).
    message : str
        The solver's own status text, or why the check failed.
    residual : float
        ``max |B u - origin - scale d|`` of the reported answer (inf if there is none).
    bound_violation : float
        ``max(0, u_min - u, u - u_max)`` over effectors (inf if there is no answer).
    upper_bound : float
        The upper bound on λ that the duals prove (weak duality), in units of
        ``d``; ``scale <= upper_bound <= scale (1 + OPTIMALITY_RTOL)`` plus
        rounding for a proved answer.  NaN when nothing was proved.
    """

    scale: float
    u: np.ndarray
    status: str
    message: str
    residual: float
    bound_violation: float
    upper_bound: float = float("nan")

    @property
    def ok(self) -> bool:
        """True when ``status == "optimal"``."""
        return self.status == "optimal"


class SetData(Protocol):
    """What a backend reads from a set (e.g. an ``AttainableMomentSet``).

    Attributes
    ----------
    B : numpy.ndarray, shape (k, m)
    u_min, u_max : numpy.ndarray, shape (m,)
    origin : numpy.ndarray, shape (k,)
        The absolute reference point, inside the set.
    k, m : int
    """

    @property
    def B(self) -> np.ndarray: ...
    @property
    def u_min(self) -> np.ndarray: ...
    @property
    def u_max(self) -> np.ndarray: ...
    @property
    def origin(self) -> np.ndarray: ...
    @property
    def k(self) -> int: ...
    @property
    def m(self) -> int: ...


class RayProblem:
    """The data of the ray LP for one set, copied once, plus the check tolerances.

    Parameters
    ----------
    ams : SetData
        Anything with float arrays ``B`` (k, m), ``u_min`` (m,), ``u_max`` (m,),
        ``origin`` (k,) and ints ``k``, ``m``; the arrays are copied.

    Attributes
    ----------
    B : numpy.ndarray, shape (k, m)
    u_min, u_max : numpy.ndarray, shape (m,)
    origin : numpy.ndarray, shape (k,)
    k, m : int
    scale_ref : float
        ``max(max|origin|, sum_j max_i |B_ij| * max(|u_min_j|, |u_max_j|))``,
        a bound on the size of every term of ``B u - origin``.
    residual_tol : float
        ``CHECK_RTOL * scale_ref``.
    bound_tol : float
        ``CHECK_RTOL * max(u_max - u_min)``; if every effector has a zero range,
        ``CHECK_RTOL * max(1, max|u|)`` instead.
    """

    __slots__ = ("B", "bound_tol", "k", "m", "origin", "residual_tol", "scale_ref", "u_max", "u_min")

    def __init__(self, ams: SetData) -> None:
        B = np.array(ams.B, dtype=np.float64, order="C")
        u_min = np.array(ams.u_min, dtype=np.float64)
        u_max = np.array(ams.u_max, dtype=np.float64)
        origin = np.array(ams.origin, dtype=np.float64)
        k = int(ams.k)
        m = int(ams.m)
        if B.shape != (k, m):
            raise ShapeError(f"ams.B has shape {B.shape}; expected (k, m) = ({k}, {m})")
        if u_min.shape != (m,) or u_max.shape != (m,):
            raise ShapeError(
                f"ams.u_min and ams.u_max have shapes {u_min.shape} and {u_max.shape}; expected ({m},)"
            )
        if k < 1 or m < 1:
            raise ShapeError(f"the set needs k >= 1 rows and m >= 1 effectors; got k = {k}, m = {m}")
        if origin.shape != (k,):
            raise ShapeError(f"ams.origin has shape {origin.shape}; expected ({k},)")
        for arr in (B, u_min, u_max, origin):
            arr.flags.writeable = False
        self.B = B
        self.u_min = u_min
        self.u_max = u_max
        self.origin = origin
        self.k = k
        self.m = m
        umag = np.maximum(np.abs(u_min), np.abs(u_max))
        col = np.abs(B).max(axis=0) if k > 0 and m > 0 else np.zeros(m)
        # Relative to the set's own size (no absolute floor: a set of size 1e-6 is checked to 1e-13).
        self.scale_ref = float(max(np.abs(origin).max(initial=0.0), float(col @ umag), np.finfo(float).tiny))
        self.residual_tol = CHECK_RTOL * self.scale_ref
        span = float((u_max - u_min).max(initial=0.0))
        if span > 0.0:
            self.bound_tol = CHECK_RTOL * span
        else:
            self.bound_tol = CHECK_RTOL * max(1.0, float(umag.max(initial=0.0)))


def as_direction(problem: RayProblem, direction: np.ndarray) -> np.ndarray:
    """Return ``direction`` as a float64 (k,) array; only the shape is checked (the caller validates)."""
    d = np.asarray(direction, dtype=np.float64)
    if d.shape != (problem.k,):
        raise ShapeError(f"direction has shape {d.shape}; expected ({problem.k},)")
    return d


def failed_solution(problem: RayProblem, status: str, message: str) -> LPSolution:
    """An :class:`LPSolution` without an answer (NaN scale and u, infinite residual).

    Parameters
    ----------
    problem : RayProblem
    status : str
        Any status but ``"optimal"``.
    message : str
        The solver's status text or the error.
    """
    return LPSolution(
        scale=float("nan"),
        u=np.full(problem.m, np.nan),
        status=status,
        message=message,
        residual=float("inf"),
        bound_violation=float("inf"),
    )


def check_solution(
    problem: RayProblem,
    direction: np.ndarray,
    u: np.ndarray | None,
    lam: float | None,
    status: str,
    message: str,
    dual: np.ndarray | None = None,
    *,
    upper_bound: float = float("nan"),
) -> LPSolution:
    """Check an answer in the caller's units and build the :class:`LPSolution`.

    A non-optimal ``status`` gives NaN ``scale`` and ``u``.  For an optimal one
    the residual ``max |B u - origin - lam d|`` and the bound violation are
    recomputed here; the status becomes ``"check_failed"`` (NaN scale and u,
    measured residual and violation kept) when the residual exceeds
    ``problem.residual_tol``, the violation exceeds ``problem.bound_tol``, the
    answer is not finite or ``lam`` is negative beyond noise, or -- given
    ``dual`` -- when those multipliers do not prove ``lam`` optimal
    (:func:`optimality_gap_failure`).  Tiny negative ``lam``
    (``|lam d| < LAM_CLAMP * scale_ref``) is clamped to 0.

    :class:`LPRayBackend` proves optimality in scaled units first
    (:meth:`ScaledRayLP.certify`) and then calls this without ``dual``.

    Parameters
    ----------
    problem : RayProblem
        The set's data and tolerances.
    direction : numpy.ndarray, shape (k,)
        The direction as given to ``solve`` (not normalised).
    u : numpy.ndarray, shape (m,), or None
        The effector commands (None if the solver returned none).
    lam : float or None
        The scale, in units of ``direction``.
    status : str
        The status mapped from the solver's own (one of :data:`STATUSES`).
    message : str
        The solver's status text.
    dual : numpy.ndarray, shape (k,), optional
        Multipliers of the rows ``B u - lam d = origin`` (an optimality certificate, any sign).
    upper_bound : float, optional
        The proved upper bound on λ, carried into the solution.

    Returns
    -------
    LPSolution
    """
    if status != "optimal":
        return failed_solution(problem, status, message)
    if u is None or lam is None:
        return failed_solution(problem, "check_failed", f"solver reported {message!r} but returned no solution")
    u = np.asarray(u, dtype=np.float64)
    lam = float(lam)
    if u.shape != (problem.m,):
        return failed_solution(
            problem, "check_failed", f"solver returned u of shape {u.shape}; expected ({problem.m},)"
        )
    if lam < 0.0 and -LAM_CLAMP * problem.scale_ref / float(_MAX(np.abs(direction))) < lam:
        lam = 0.0
    # Written so that NaN anywhere fails the "<=" tests below.
    r = problem.B @ u
    r -= problem.origin
    r -= lam * direction
    residual = float(_MAX(np.abs(r)))
    violation = max(float(_MAX(problem.u_min - u)), float(_MAX(u - problem.u_max)))
    if violation < 0.0:  # noqa: PLR1730 - NaN stays NaN (max() would not keep it)
        violation = 0.0
    why = None
    if not math.isfinite(lam):
        why = f"solver returned lam = {lam}"
    elif lam < 0.0:
        why = f"solver returned lam = {lam:.3g} < 0"
    elif not residual <= problem.residual_tol:
        why = f"residual max|B u - origin - lam d| = {residual:.3g} exceeds {problem.residual_tol:.3g}"
    elif not violation <= problem.bound_tol:
        why = f"bound violation {violation:.3g} exceeds {problem.bound_tol:.3g}"
    elif dual is not None:
        why = optimality_gap_failure(problem, direction, lam, dual)
        if why is None:
            upper_bound = dual_bound(problem, direction, dual)
    if why is not None:
        return LPSolution(
            scale=float("nan"),
            u=np.full(problem.m, np.nan),
            status="check_failed",
            message=f"post-solve check failed ({message}): {why}",
            residual=residual if math.isfinite(residual) else float("inf"),
            bound_violation=violation if math.isfinite(violation) else float("inf"),
        )
    return LPSolution(
        scale=lam, u=u, status="optimal", message=message, residual=residual, bound_violation=violation,
        upper_bound=float(upper_bound),
    )


def dual_bound(problem: RayProblem, direction: np.ndarray, dual: np.ndarray) -> float:
    """The upper bound on λ that multipliers ``y`` of the rows ``B u - λ d = origin`` prove (caller's units).

    For every feasible (u, λ), ``λ (y·d) = y·B u - y·origin``, and ``y·B u`` is
    at most the support ``y·B mid + Σ_j |y·B_j| half_j`` of the box, so
    ``λ <= (support - y·origin) / (y·d)`` whenever ``y·d > 0`` (``y`` is turned
    to make it so; any sign convention of a solver's duals works).  At the
    optimum the LP's own duals make the bound tight.

    Returns
    -------
    float
        The bound, in units of ``direction``; ``inf`` when ``y·d`` is zero
        (the multipliers prove nothing).
    """
    y = np.asarray(dual, dtype=np.float64)
    yd = float(y @ direction)
    if yd < 0.0:
        y, yd = -y, -yd
    if not yd > 0.0 or not np.all(np.isfinite(y)):
        return float("inf")
    yB = y @ problem.B
    mid = 0.5 * (problem.u_min + problem.u_max)
    half = 0.5 * (problem.u_max - problem.u_min)
    support = float(yB @ mid + np.abs(yB) @ half)
    return (support - float(y @ problem.origin)) / yd


def optimality_gap_failure(problem: RayProblem, direction: np.ndarray, lam: float, dual: np.ndarray) -> str | None:
    """Why ``lam`` is not proved optimal by ``dual`` in the caller's units (None when it is).

    Proved means the dual bound is at most ``OPTIMALITY_RTOL * lam`` plus its
    rounding floor above ``lam`` (and not below it by more than that floor).
    """
    y = np.asarray(dual, dtype=np.float64)
    bound = dual_bound(problem, direction, y)
    yd = abs(float(y @ direction))
    if not math.isfinite(bound):
        return "not proved optimal: the duals prove no bound (y·d = 0)"
    umag = np.maximum(np.abs(problem.u_min), np.abs(problem.u_max))
    size = float(np.abs(y) @ (np.abs(problem.B) @ umag + np.abs(problem.origin)))
    floor = 16.0 * (problem.m + problem.k + 2) * _EPS * size / yd + CHECK_RTOL * problem.scale_ref * float(np.abs(y).sum()) / yd
    if bound - lam > OPTIMALITY_RTOL * lam + floor:
        return f"not proved optimal: the solver's duals bound lam by {bound:.9g}, {bound - lam:.3g} above lam = {lam:.9g}"
    if lam - bound > floor:
        return f"lam = {lam:.9g} exceeds the dual bound {bound:.9g} by {lam - bound:.3g}"
    return None
