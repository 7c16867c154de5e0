"""LP backends for the direct-allocation ray problem (eq. 5 of Zhang et al. 2021).

For a set ``{B u : u_min <= u <= u_max}`` with reference point ``origin`` and a
direction ``d``, every backend solves::

    maximise lam  subject to  B u - lam d = origin,  u_min <= u <= u_max,  lam >= 0

so ``origin + lam d`` is on the boundary of the set -- always in the one
equilibrated form of :class:`~alloc.rays.lp._scaled_lp.ScaledRayLP` (unit box,
rows of unit size, unit direction, power-of-two scales mapped back exactly),
whatever the magnitudes.  A backend is built once per set
(:func:`make_lp_solver`) and called once per direction (``solver.solve(d)``);
its answer is proved optimal from the solver's duals before it is reported
(:meth:`~alloc.rays.lp._proof.RayProof.certify`) and re-checked in the
caller's units (:func:`~alloc.rays.lp._problem.check_solution`).

Adding a solver: write one module with a subclass of
:class:`~alloc.rays.lp._backend.LPRayBackend` that declares ``method``,
``package`` and ``STATUS_MAP`` and implements ``_build(module, lp)`` (``lp`` a
``ScaledRayLP``: ``G z - t d_hat = c``, ``-1 <= z <= 1``, ``t >= 0``) and
``_run(d_hat) -> RawAnswer`` (the scaled point ``z``, ``t`` and the
multipliers of the k equality rows, any sign), then add its record to
:data:`alloc.rays.methods.METHODS`.  Solver packages are imported only when a
backend is constructed.
"""

from __future__ import annotations

import importlib

from ...errors import UnknownMethodError
from ..methods import METHODS, method_names
from ._backend import LPRaySolver
from ._problem import LPSolution, SetData

__all__ = ["LP_METHODS", "LPRaySolver", "LPSolution", "SetData", "available_lp_methods", "make_lp_solver"]

#: Every LP method name alloc knows, fastest-first (read from the method table).
LP_METHODS: tuple[str, ...] = method_names("lp")


def _backend_class(method: str) -> type:
    if not isinstance(method, str) or method not in LP_METHODS:
        known = ", ".join(repr(name) for name in LP_METHODS)
        raise UnknownMethodError(f"unknown LP method {method!r}; known LP methods: {known}")
    module_name, class_name = METHODS[method].backend  # type: ignore[misc]
    module = importlib.import_module(f"{__name__}.{module_name}")
    return getattr(module, class_name)


def available_lp_methods() -> tuple[str, ...]:
    """The LP methods whose packages import here.

    ``"cvxpy:X"`` also needs ``X`` in ``cvxpy.installed_solvers()``.  This
    imports the solver packages (cvxpy takes about a second).

    Returns
    -------
    tuple of str
        A subset of :data:`LP_METHODS`, in the same order.
    """
    return tuple(name for name in LP_METHODS if _backend_class(name).is_available())


def make_lp_solver(method: str, ams: SetData, *, warm_start: bool = True) -> LPRaySolver:
    """Build the ray LP solver ``method`` for one set.

    Parameters
    ----------
    method : str
        One of :data:`LP_METHODS`: ``"lp:highs"``, ``"lp:clarabel"``,
        ``"cvxpy:HIGHS"``, ``"cvxpy:CLARABEL"``, ``"scipy"``.
    ams : SetData
        The set; only ``B`` (k, m), ``u_min`` (m,), ``u_max`` (m,),
        ``origin`` (k,) (float arrays) and ``k``, ``m`` (ints) are read.
    warm_start : bool, default True
        Re-use solver state between directions where the backend supports it
        (``lp:highs``: keep the basis; False clears it before every run).

    Returns
    -------
    LPRaySolver
        An object with ``method`` and ``solve(direction) -> LPSolution``.

    Raises
    ------
    UnknownMethodError
        If ``method`` is not in :data:`LP_METHODS` (the message lists them).
    SolverUnavailableError
        If the package the method needs is not installed.
    """
    cls = _backend_class(method)
    return cls(ams, warm_start=warm_start)
