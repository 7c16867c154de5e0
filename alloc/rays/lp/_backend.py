"""The one solve path of every LP backend, and how a solver library's failures map onto it.

:class:`LPRayBackend` scales the direction, runs the backend, maps its status,
proves the answer (:meth:`~alloc.rays.lp._scaled_lp.ScaledRayLP.certify`) and
checks it in the caller's units (:func:`~alloc.rays.lp._problem.check_solution`);
a backend supplies only ``_build`` and ``_run`` (:class:`RawAnswer`) and its
status table.

Boundary origins: the proof holds to rounding, which is not small when the
origin lies on a vertex, edge or facet of the set.  Every answer then passes
one more review, the same for every backend
(:class:`~alloc.rays.lp._boundary.BoundaryReview`): a small set is solved in
exact rational arithmetic and any answer off that is replaced by it; on a
large one λ = 0 and ``"infeasible"`` stand only with a certificate that the
direction leaves the set at the origin, else ``"check_failed"``.  A set of
one point (rank 0) gives λ = 0 without asking a solver.

Solver failures (:func:`solver_exception`): a solver library that raises while
solving one direction gives that direction the status ``"failed"`` (the
message names the backend, the call and what it said) and the batch goes on;
a library that cannot build the model for the set, raises in a way that says
it does not work here (``TypeError``, ``AttributeError``, ...) or panics
raises :class:`~alloc.errors.SolverFailedError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import ClassVar

import numpy as np

from ...errors import AllocError, SolverFailedError
from ._packages import importable, require_package
from ._problem import LPSolution, RayProblem, SetData, as_direction, check_solution, failed_solution
from ._scaled_lp import ScaledRayLP

__all__ = ["LPRayBackend", "LPRaySolver", "RawAnswer", "solver_exception", "solver_failed"]


@dataclass(frozen=True)
class RawAnswer:
    """What a backend's solver said for one scaled direction, before alloc proves it.

    Everything is in the units of the scaled LP the backend was built from
    (:class:`ScaledRayLP`): ``G z - t d_hat = c``, ``-1 <= z <= 1``, ``t >= 0``.

    Attributes
    ----------
    status : object
        The solver's own status, looked up in the backend's ``STATUS_MAP``
        (anything not in it is ``"failed"``).
    message : str
        The solver's status text, or the error it raised.
    z : numpy.ndarray, shape (m,), or None
        The scaled effector point, if the solver returned one.
    t : float or None
        The scaled boundary scale (``lam = t / s_d``).
    dual : numpy.ndarray, shape (k,), or None
        Multipliers of the k equality rows ``G z - t d_hat = c`` (any sign
        convention), the optimality certificate (:func:`scaled_dual_bound`).
    """

    status: object
    message: str
    z: np.ndarray | None = None
    t: float | None = None
    dual: np.ndarray | None = None


#: Longest solver text quoted in a message (cvxpy's "Cannot unpack invalid solution" prints whole arrays).
_QUOTE_MAX = 300

#: Exceptions a solver library raises when one solve fails (numerical trouble, a status it cannot unpack,
#: a C++ exception turned into RuntimeError): that direction's status becomes "failed".  Clarabel raises a
#: bare ``Exception`` for bad data; that is counted here too.  Subclasses in :data:`_MODEL_LEVEL` are not.
_PER_DIRECTION: tuple[type[BaseException], ...] = (ValueError, RuntimeError, ArithmeticError)
#: Subclasses of the above that say the library does not work here at all (not one bad solve).
_MODEL_LEVEL: tuple[type[BaseException], ...] = (NotImplementedError, RecursionError)


def _quote(exc: BaseException) -> str:
    """``"Type: text"`` of an exception on one line, at most :data:`_QUOTE_MAX` characters of text."""
    text = " ".join(str(exc).split())
    if len(text) > _QUOTE_MAX:
        text = text[: _QUOTE_MAX - 3] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _is_panic(exc: BaseException) -> bool:
    """True for a Rust panic surfacing through pyo3 (``pyo3_runtime.PanicException``, a ``BaseException``)."""
    return type(exc).__name__ == "PanicException"


def solver_failed(method: str, what: str) -> SolverFailedError:
    """The :class:`~alloc.errors.SolverFailedError` for backend ``method``: its name, what happened, what to try.

    Parameters
    ----------
    method : str
        The backend's method name (``"lp:highs"``, ``"cvxpy:HIGHS"``, ...), which starts the message.
    what : str
        What the solver library did or said (one line).

    Returns
    -------
    SolverFailedError
        For the caller to raise (``raise solver_failed(...) from exc``).
    """
    others = ", ".join(repr(name) for name in ("lp:highs", "scipy", "lp:clarabel") if name != method)
    return SolverFailedError(
        f"{method}: {' '.join(what.split())}; try another LP backend ({others}) or a geometric method "
        f"('hrep' for rays, 'geometric' for allocation), and please report it with the set"
    )


def solver_exception(
    method: str, call: str, exc: BaseException, per_direction: tuple[type[BaseException], ...] = ()
) -> RawAnswer:
    """Map an exception a solver library raised while solving one direction.

    Call it from ``except BaseException as exc:`` around the library calls of
    a backend's ``_run`` (and nothing else); it returns or raises.

    Parameters
    ----------
    method : str
        The backend's method name (named in the message).
    call : str
        The library call that raised, e.g. ``"problem.solve"``.
    exc : BaseException
        What it raised.
    per_direction : tuple of exception types, optional
        The library's own exceptions for a failed solve (e.g. ``cvxpy.error.SolverError``),
        besides ``ValueError``, ``RuntimeError``, ``ArithmeticError`` and a bare ``Exception``.

    Returns
    -------
    RawAnswer
        Status ``"error"`` (reported as ``"failed"`` for this direction only) with
        the message ``"<method>: <call> raised <Type>: <text>"``, for a failed solve.

    Raises
    ------
    SolverFailedError
        For a Rust panic (the solver's state cannot be trusted afterwards) or any
        other exception (``TypeError``, ``AttributeError``, ``NotImplementedError``,
        ...: the library does not work here, for any direction), chained to ``exc``.
    BaseException
        ``exc`` itself for ``KeyboardInterrupt``, ``SystemExit``, ``MemoryError``
        and alloc's own errors, which are not the solver's to map.
    """
    if _is_panic(exc):
        raise solver_failed(method, f"{call} panicked ({_quote(exc)}); the solver cannot be used further") from exc
    if not isinstance(exc, Exception) or isinstance(exc, (MemoryError, AllocError)):
        raise exc
    if (type(exc) is Exception or isinstance(exc, _PER_DIRECTION + per_direction)) and not isinstance(exc, _MODEL_LEVEL):
        return RawAnswer("error", f"{method}: {call} raised {_quote(exc)}")
    raise solver_failed(method, f"{call} raised {_quote(exc)}") from exc


class LPRayBackend:
    """The one solve path of every LP backend: scale, build once, then per direction run, map, prove, check.

    A backend declares ``method``, ``package`` (the module it needs) and
    ``STATUS_MAP`` (its solver's statuses to :data:`STATUSES`), and implements
    ``_build(module, lp)`` (once per set, ``lp`` a :class:`ScaledRayLP`: the
    scaled data ``lp.G`` (k, m), ``lp.c`` (k,), box ``[-1, 1]``, ``t >= 0``) and
    ``_run(d_hat) -> RawAnswer`` (once per direction; ``d_hat`` (k,) is the
    scaled direction, the answer is in scaled units with the row duals).
    :meth:`solve` scales the direction, proves every answer
    (:meth:`ScaledRayLP.certify`), maps it back (exactly: powers of two) and
    checks it in the caller's units (:func:`check_solution`), so no backend
    can skip either step.

    Parameters
    ----------
    ams : SetData
        The set: ``B`` (k, m), ``u_min`` (m,), ``u_max`` (m,), ``origin`` (k,), ``k``, ``m``.
    warm_start : bool, default True
        Re-use solver state between directions where the backend supports it.

    Raises
    ------
    SolverUnavailableError
        If the backend's package is not installed (the message names it).
    SolverFailedError
        If the solver library cannot build the model for this set: a backend's
        own check failed, or ``_build`` raised anything but an
        :class:`~alloc.errors.AllocError` (that exception is the cause).
        :meth:`solve` raises it too when the library fails in a way that is
        not one direction's (see :func:`solver_exception`).
    """

    method: ClassVar[str] = ""
    package: ClassVar[str] = ""
    pip_name: ClassVar[str | None] = None
    STATUS_MAP: ClassVar[dict[object, str]] = {}

    @classmethod
    def is_available(cls) -> bool:
        """True if the backend's package imports."""
        return importable(cls.package)

    def __init__(self, ams: SetData, *, warm_start: bool = True) -> None:
        module = require_package(self.package, self.method, self.pip_name)
        self.warm_start = bool(warm_start)
        self._problem = RayProblem(ams)
        self._scaled = ScaledRayLP(self._problem)
        from ._boundary import BoundaryReview

        self._boundary = BoundaryReview(self._problem, self._scaled, ams)
        try:
            self._build(module, self._scaled)
        except AllocError:
            raise
        except BaseException as exc:
            if not (_is_panic(exc) or isinstance(exc, Exception)) or isinstance(exc, MemoryError):
                raise
            raise solver_failed(self.method, f"building the ray LP for this set failed: {_quote(exc)}") from exc

    def _build(self, module: ModuleType, lp: ScaledRayLP) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _run(self, d_hat: np.ndarray) -> RawAnswer:  # pragma: no cover - abstract
        raise NotImplementedError

    def solve(self, direction: np.ndarray) -> LPSolution:
        """Solve the ray LP for one direction.

        Parameters
        ----------
        direction : numpy.ndarray, shape (k,)
            Finite and non-zero (the caller validates); not normalised.

        Returns
        -------
        LPSolution
            ``scale`` is in units of the length of ``direction``; ``"optimal"``
            only when proved (see :meth:`ScaledRayLP.certify`).  A solver that
            fails on this direction (an error status, or an exception
            :func:`solver_exception` maps) gives ``"failed"``, its message
            naming the backend and what the solver said.

        Raises
        ------
        SolverFailedError
            If the solver library fails in a way that is not this direction's
            (a panic, or an exception saying the library does not work here).
        """
        p = self._problem
        lp = self._scaled
        d = as_direction(p, direction)
        d_hat, s_d = lp.scale_direction(d)
        if lp.rank == 0:
            # The set is one point (B = 0, or no effector moves): every direction leaves it at once.  No solver
            # is asked, as its t of about 1e-17 would miss the residual tolerance of a set of size 0.
            return check_solution(p, d, lp.to_original(np.zeros(p.m), 0.0, s_d)[0], 0.0, "optimal",
                                  "the set is a single point: λ = 0", upper_bound=0.0)
        raw = self._run(d_hat)
        status = self.STATUS_MAP.get(raw.status, "failed")
        if status != "optimal":
            sol = failed_solution(p, status, raw.message)
        else:
            proof = lp.certify(d_hat, raw.z, raw.t, raw.dual)
            if proof.why is not None:
                sol = failed_solution(p, "check_failed", f"post-solve check failed ({raw.message}): {proof.why}")
            else:
                u, lam = lp.to_original(proof.z, proof.t, s_d)
                sol = check_solution(p, d, u, lam, "optimal", raw.message, upper_bound=proof.upper / s_d)
        return self._boundary.review(d, d_hat, sol)


#: The type :func:`alloc.rays.lp.make_lp_solver` returns.
LPRaySolver = LPRayBackend
