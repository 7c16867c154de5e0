"""``alloc allocate``: your own demands allocated by direct allocation (the default) or any allocator of the registry."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..allocation.direct import DIRECT_SOLVERS, FORMER_SOLVER_NAMES
from ..allocation.registry import ALLOCATORS
from ..errors import AllocError
from ._args import option_arg, options_record, parse_options
from ._emit import emit, rows_format, rows_report
from ._provenance import provenance
from ._sets import file_units, load_set_arg, set_record

__all__ = ["ALLOCATOR_CONVENTION", "ALLOCATOR_NOTES", "CONVENTION", "METHOD_CHOICES", "NOTES", "add_parser", "run"]

#: ``--method`` choices: every allocator of the registry, then the direct-allocation solvers (each meaning
#: ``direct`` by that solver, as ``--option solver=...`` does).
METHOD_CHOICES: tuple[str, ...] = tuple(ALLOCATORS) + DIRECT_SOLVERS + tuple(FORMER_SOLVER_NAMES)

#: How ``alloc allocate`` writes moments (the ``convention`` field of its JSON; the same for its CSV).
CONVENTION = ("absolute moment coordinates, as B u: demand = origin + the demands file's row (the file's rows are "
              "relative to the set's origin), achieved = B u = origin + min(scale, 1) (demand - origin)")

#: The meaning of the columns (the ``notes`` field of the JSON).
NOTES: dict[str, str] = {
    "scale": "λ of the demand's ray from the origin: >= 1 inside the AMS (produced exactly), < 1 outside (scaled back to "
    "the boundary by the factor λ); null for a zero demand (the origin itself: no ray)",
    "status": "optimal: produced exactly; scaled: outside the AMS, the boundary point along it produced instead "
    "(achieved = origin + λ (demand - origin)); anything else: the LP failed and u is null",
    "residual": "max |B u - achieved| over the channels, recomputed after the solve",
}


#: How ``alloc allocate --method M`` writes moments for an allocator other than ``direct``.
ALLOCATOR_CONVENTION = ("absolute moment coordinates, as B u: demand = origin + the demands file's row (the file's rows are "
                        "relative to the set's origin), achieved = B u")

#: The meaning of the columns for an allocator other than ``direct``.
ALLOCATOR_NOTES: dict[str, str] = {
    "error": "||B u - demand|| (2-norm, moment units), recomputed from u",
    "status": "met: error <= tol; unmet: the allocator's answer misses the demand by more; max_iter: an iterative method "
    "stopped at its iteration limit; check_failed: the answer failed its optimality check (wls)",
    "iterations": "pseudo-inverse solves (pinv family, daisy: groups), working-set changes + 1 (wls, mls, sls), "
    "iterations (fxp, ip)",
    "active": "effectors at a bound",
}


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc allocate`` and its options to the command's sub-parsers."""
    a = sub.add_parser(
        "allocate",
        help="allocate your demands (direct allocation, or any allocator by --method)",
        description="Direct allocation (the default --method) of each demand; the demands file's rows are relative to the set's origin (e.g. "
        "deviations from hover).  Output columns: u (the commands), scale (λ of the demand's ray: >= 1 inside the AMS; "
        "< 1 outside, then the demand is scaled back to the boundary; null/empty for a zero demand), demand and achieved "
        "(both absolute, as B u: demand = origin + row, achieved = B u), status (optimal: produced exactly; scaled: "
        "outside the AMS and scaled back by λ; otherwise the LP's failure) and residual (max |B u - achieved|).  "
        "The JSON also states the convention, the set's units and these notes.  "
        "Any other allocator by --method (with --option KEY=VALUE): columns u, demand and achieved (absolute, as B u), "
        "error (||B u - demand||), status (met, unmet, max_iter, check_failed), iterations and active.",
    )
    a.add_argument("--set", required=True, metavar="NAME_OR_FILE", help="built-in set name (alloc sets) or set file (.json, .mat, .csv)")
    a.add_argument("--demands", type=Path, required=True, metavar="FILE",
                   help=".json, .csv or .npy with one demand per row, relative to the set's origin")
    a.add_argument("--method", default="direct", choices=METHOD_CHOICES, metavar="M",
                   help=f"an allocator ({', '.join(ALLOCATORS)}; default direct, by the solver 'auto': 'hrep' when "
                   "the set's facets fit in memory, else 'lp:highs'), or a direct-allocation solver "
                   f"({', '.join(DIRECT_SOLVERS)}; 'geometric' is the former name of 'hrep'): direct allocation by it")
    option_arg(a, scope="; direct takes solver=NAME (one of the solvers above)")
    a.add_argument("--out", type=Path, metavar="FILE", help="write .json or .csv (by its ending); default: JSON to stdout")
    return a


def run(args: argparse.Namespace) -> int:
    """Run ``alloc allocate`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc allocate`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 on success; bad input raises :class:`~alloc.errors.AllocError`, which
        :func:`alloc.cli.main` turns into status 2.
    """
    from ..runtime.files import load_rows

    method, options = _method_and_options(args.method, parse_options(args.option))  # option names before any file
    rows_format(args.out, "json")
    ams, path = load_set_arg(args.set)
    demands = load_rows(args.demands, what="demands", key="demands")
    extra = {"set": str(args.set)}
    if method == "direct":
        columns, ran = _direct_columns(ams, demands, options["solver"])
        extra |= {"method": ran, "origin": ams.origin, "convention": CONVENTION}
        notes = NOTES
    else:
        columns, tol = _allocator_columns(ams, demands, method, options)
        extra |= {"method": method, "options": options_record(options), "tol": tol, "origin": ams.origin,
                  "convention": ALLOCATOR_CONVENTION}
        notes = ALLOCATOR_NOTES
    report, writer = rows_report(args.out, columns, "json",
                                 extra=extra | {"units": file_units(ams), "notes": notes,
                                                "set_file": set_record(args.set, path), "provenance": provenance()})
    return emit(report, writer)


def _method_and_options(name: str, options: dict[str, object]) -> tuple[str, object]:
    """The registry method of ``--method`` and its options, checked (a solver name stands for direct by that solver).

    Returns ``("direct", {"solver": NAME})`` for direct allocation, else the
    method and its resolved options instance; a refusal names the method and
    the option.
    """
    if name in DIRECT_SOLVERS or name in FORMER_SOLVER_NAMES:
        if "solver" in options:
            raise AllocError(f"--method {name} is direct allocation by that solver; --option solver=... names another: give one")
        return "direct", {"solver": FORMER_SOLVER_NAMES.get(name, name)}
    if name != "direct":
        from ..allocation.registry import resolve_options

        try:
            return name, resolve_options(name, options)
        except AllocError as exc:
            raise type(exc)(f"--method {name}: {exc}") from None
    unknown = sorted(set(options) - {"solver"})
    if unknown:
        raise AllocError(f"--option {unknown[0]}=...: method 'direct' has no option {unknown[0]!r}; allowed: solver")
    solver = options.get("solver", "auto")
    solver = FORMER_SOLVER_NAMES.get(solver, solver) if isinstance(solver, str) else solver
    if solver not in DIRECT_SOLVERS:
        raise AllocError(f"--option solver={solver}: method 'direct' takes a solver from {', '.join(DIRECT_SOLVERS)}")
    return "direct", {"solver": solver}


def _direct_columns(ams, demands: np.ndarray, solver: str) -> tuple[dict[str, np.ndarray], str]:
    """The columns of direct allocation by ``solver`` and the solver that ran."""
    from ..allocation import direct_allocation
    from ..allocation.direct import resolve_direct_solver

    res = direct_allocation(ams, demands, solver=solver)
    zero = ~np.any(demands != 0.0, axis=1)  # (direct_allocation has checked the shape)
    scale = np.array([None if z else float(v) for z, v in zip(zero, res.scale)], dtype=object)
    columns = {"u": res.u, "scale": scale, "achieved": ams.origin + res.achieved, "status": res.outcome, "residual": res.residual,
               "demand": ams.origin + demands}
    return columns, resolve_direct_solver(ams, solver)


def _allocator_columns(ams, demands: np.ndarray, method: str, options: object):
    """The columns of ``method`` with its resolved ``options`` (refusals name the method) and the tolerance."""
    from ..allocation import allocate

    try:
        res = allocate(ams, demands, method=method, options=options)
    except AllocError as exc:
        raise type(exc)(f"--method {method}: {exc}") from None
    columns = {"u": res.u, "demand": ams.origin + np.atleast_2d(demands), "achieved": ams.origin + res.achieved,
               "error": res.error, "status": res.status, "iterations": res.iterations, "active": res.active}
    return columns, res.tol

