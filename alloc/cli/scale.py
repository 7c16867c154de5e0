"""``alloc scale``: λ(d) of your own directions."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..rays import ALL_METHODS, AUTO_METHOD
from ._emit import emit, rows_format, rows_report
from ._provenance import provenance
from ._sets import load_set_arg, set_record

__all__ = ["CONVENTION", "add_parser", "run"]

#: What ``alloc scale`` writes (the ``convention`` field of its JSON).
CONVENTION = ("scale: the largest λ >= 0 with origin + λ d in the set, for each direction d of the file "
              "(d relative to the set's origin), in units of d's length; dimensionless")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc scale`` and its options to the command's sub-parsers."""
    s = sub.add_parser("scale", help="boundary scale λ of your own directions", description="λ(d) for each direction in a file.")
    s.add_argument("--set", required=True, metavar="NAME_OR_FILE", help="built-in set name (alloc sets) or set file (.json, .mat, .csv)")
    s.add_argument("--directions", type=Path, required=True, metavar="FILE", help=".json, .csv or .npy with one direction per row")
    s.add_argument("--method", default=AUTO_METHOD, choices=(AUTO_METHOD,) + ALL_METHODS, metavar="M",
                   help="ray method (default auto: hrep when the set's facets fit in memory, else lp:highs)")
    s.add_argument("--out", type=Path, metavar="FILE", help="write .json or .csv (by its ending); default: CSV to stdout")
    return s


def run(args: argparse.Namespace) -> int:
    """Run ``alloc scale`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc scale`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 on success; bad input raises :class:`~alloc.errors.AllocError`, which
        :func:`alloc.cli.main` turns into status 2.
    """
    from ..rays import resolve_method, solve_rays
    from ..runtime.files import load_rows

    rows_format(args.out, "csv")  # a bad --out is refused before any work
    ams, path = load_set_arg(args.set)
    d = load_rows(args.directions, what="directions", key="directions")
    res = solve_rays(ams, d, method=args.method)
    method = resolve_method(ams, args.method)
    report, writer = rows_report(args.out, {"scale": res.scale, "status": res.status}, "csv",
                                 extra={"set": str(args.set), "set_file": set_record(args.set, path), "method": method,
                                        "convention": CONVENTION, "provenance": provenance()})
    return emit(report, writer)
