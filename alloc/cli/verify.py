"""``alloc verify``: every ray method against a reference LP on random directions (accuracy, timing, figures)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .._helpers import format_duration
from ..errors import AllocError
from ..rays import ALL_METHODS
from ._args import seed_int, set_source_args
from ._emit import Report, emit
from ._execution import stage
from ._files import ArraysFile, Figure, JsonFile
from ._formatting import fmt_ratio, table_text
from ._sets import input_record, set_from_args, set_units

__all__ = ["FIGURES", "add_parser", "run"]

#: The figures ``alloc verify`` writes; a run that does not write one (``--no-figures``, or no method
#: besides the reference) removes the earlier run's copy, so no stale figure sits beside the new report.
FIGURES: tuple[str, ...] = ("verify_scale.png", "verify_time.png", "verify_error.png")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc verify`` and its options to the command's sub-parsers."""
    v = sub.add_parser(
        "verify",
        help="compare every ray method with a reference LP on random directions (accuracy and timing)",
        description="Solver verification: every ray method against the reference LP on N random directions "
        "(uniform on the unit sphere), with accuracy, timing, figures and a JSON report.",
    )
    set_source_args(v)
    v.add_argument("--directions", type=int, default=10_000, metavar="N", help="number of random directions (default 10000)")
    v.add_argument("--directions-file", type=Path, metavar="FILE", help="take the directions from a .json/.csv/.npy file instead")
    v.add_argument("--seed", type=seed_int, default=0, metavar="S", help="seed of the random directions (default 0)")
    v.add_argument("--methods", nargs="+", metavar="M", choices=ALL_METHODS, help="methods to compare (default: all installed)")
    v.add_argument("--reference", default="lp:highs", choices=ALL_METHODS, metavar="M", help="reference method (default lp:highs)")
    v.add_argument("--single-calls", type=int, default=2000, metavar="N", help="single-direction calls timed per geometric method (default 2000)")
    v.add_argument("--out", type=Path, default=Path("verify-out"), metavar="DIR", help="output folder (default verify-out; made only when the run succeeds)")
    v.add_argument("--no-figures", action="store_true", help="skip the PNG figures (and remove an earlier run's from --out)")
    v.add_argument("--yes", action="store_true",
                   help="run even when the LP solves are estimated to take longer than ALLOC_TIME_LIMIT_S (default 30 min)")
    v.add_argument("--quiet", action="store_true", help="no progress (a bar on a terminal, one line per stage otherwise) and no table")
    return v


def run(args: argparse.Namespace) -> int:
    """Run ``alloc verify`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc verify`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 when every method agrees with the reference, 1 when a disagreement was found.
    """
    from .._validate import as_directions
    from ..rays.methods import get_method
    from ..rays.verify import check_size, select_methods, verify
    from ..runtime.files import AtomicWriter, load_rows

    if args.directions < 1:
        raise AllocError(f"--directions must be a positive number of directions; got {args.directions}")
    if args.single_calls < 1:
        raise AllocError(f"--single-calls must be positive; got {args.single_calls}")
    ams, source = set_from_args(args)
    directions = None
    if args.directions_file is not None:
        directions = as_directions(load_rows(args.directions_file, what="directions", key="directions"), ams.k,
                                   f"directions file {str(args.directions_file)!r}")  # refused before any work
    writer = AtomicWriter(args.out)  # checks the folder before the long run
    n = args.directions if directions is None else directions.shape[0]
    order, _ = select_methods(ams, args.methods, args.reference)  # bad methods are refused before any work
    check_size(ams, n)  # and a request too large for memory
    from ..rays.estimate import lp_seconds
    from ..runtime.budget import require_time

    n_lp_solves = n * sum(1 for m in order if get_method(m).is_lp)
    if not args.yes:
        seconds, how = lp_seconds(ams, n, order, seed=args.seed)
        require_time(f"{n:,} directions ({n_lp_solves:,} LPs)", seconds, how=how,
                     advice="ask for fewer directions or --methods, or pass --yes to run it")
    n_lp = sum(1 for m in order if get_method(m).is_lp)
    with stage("LP solves", n * n_lp, unit="LP", quiet=args.quiet) as lps:
        report = verify(
            ams,
            n_directions=args.directions,
            seed=args.seed,
            directions=directions,
            methods=args.methods,
            reference=args.reference,
            single_calls=args.single_calls,
            progress=lps.update,
        )

    data = report.to_dict(source)
    data["set"]["units"] = set_units(args, ams)
    data["input"] = input_record(args)
    out = Report(files=[JsonFile("verify.json", data), ArraysFile("verify.npz", report.to_npz), *_figures(report, ams, source)],
                 lines=lambda: _console(report, ams, source), replaces=FIGURES, status=1 if report.disagreements() else 0)
    return emit(out, writer, quiet=args.quiet, figures=not args.no_figures)


def _figures(report, ams, source: str) -> list[Figure]:
    """λ against the reference, the time per call and the disagreement (the first and last when there are other methods)."""
    from .. import plots

    label = f"{source}: k = {ams.k}, m = {ams.m}, {report.n_directions:,} directions"
    others = {name: rep.scale for name, rep in report.methods.items() if name != report.reference}
    ref = report.methods[report.reference]
    rel_err = {name: report.methods[name].rel_err for name in others}
    tolerances = {name: report.methods[name].tolerance for name in others}
    scale = Figure("verify_scale.png", lambda path: plots.plot_scale_agreement(
        report.reference, ref.scale, others, rel_err, path, title=f"λ against {report.reference} — {label}", tolerances=tolerances))
    time = Figure("verify_time.png", lambda path: plots.plot_time_histogram(
        {name: rep.per_call_s for name, rep in report.methods.items()}, path, title=f"time per single-direction call — {label}"))
    error = Figure("verify_error.png", lambda path: plots.plot_error_histogram(
        rel_err, tolerances, path, title=f"relative disagreement with {report.reference} — {label}"))
    return [scale, time, error] if others else [time]


def _console(report, ams, source: str) -> list[str]:
    """The header, the table of methods (accuracy, timing) and the methods left out."""
    rows = []
    for name, rep in report.methods.items():
        s = rep.summary()
        rows.append(
            [
                name,
                "reference" if name == report.reference else f"{rep.max_rel_err:.1e}",
                str(s["n_over_tol"]),
                format_duration(rep.per_direction_s),
                format_duration(s["per_direction_s"]["median"]),
                fmt_ratio(rep.speedup_vs_scipy),
            ]
        )
    header = ["method", "max rel err", "over tol", "time/direction", "median call", "speed-up vs scipy"]
    return [f"{source} (k = {ams.k}, m = {ams.m}, {ams.n_facets} facets), {report.n_directions:,} directions; reference {report.reference}",
            table_text(rows, header)] + [f"left out: {name} ({why})" for name, why in report.left_out.items()]
