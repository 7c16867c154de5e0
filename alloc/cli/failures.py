"""``alloc failures``: margins for every single (and double) rotor failure."""

from __future__ import annotations

import argparse
import dataclasses
from functools import partial

from ._args import executor_args, output_args, plant_arg, requirements_arg
from ._emit import Report, emit
from ._execution import stage, sweep_executor
from ._files import CsvFile, Figure, JsonFile
from ._formatting import table_text
from ._plants import load_plant_arg, plant_label, plant_record, requirements_from_args, requirements_si, tilts_text
from ._units import REPORT_UNITS_NOTE, units_field

__all__ = ["FIGURES", "add_parser", "run"]

#: The figures ``alloc failures`` writes (a run that does not write one removes the earlier run's copy).
FIGURES: tuple[str, ...] = ("failures.png",)


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc failures`` and its options to the command's sub-parsers."""
    fl = sub.add_parser(
        "failures",
        help="margins against the RMS for every single (and double) rotor failure, worst first",
        description="Rotor-failure controllability: for every rotor off (and every pair with --order 2), the AMS with "
        "origin at hover against the RMS, with the three verdicts (containment of D ⊕ M, eq. 31 over every direction "
        "certified, eq. 31 on the grid), or 'hover lost' (with the Euclidean distance) when hover is outside the failed set.",
    )
    plant_arg(fl)
    requirements_arg(fl)
    fl.add_argument("--order", type=int, choices=(1, 2), default=1, help="1: single failures; 2: single and double")
    executor_args(fl, default="serial", what="the cases",
                  note=": without the certificate (--no-directional) a case takes milliseconds, less than starting a pool "
                  "(measured here, 36 cases (--order 2) 1.7 s serially against 3.3 s on a 2-worker pool); with it, 1-4 s a "
                  "case in 4-D, where a pool can pay off")
    fl.add_argument("--no-directional", action="store_true",
                    help="skip the certified directional verdict of the nominal set and of every case (1-4 s each in 4-D): "
                    "it is then printed and written as undecided, not computed")
    output_args(fl, "failures-out")
    return fl


def run(args: argparse.Namespace) -> int:
    """Run ``alloc failures`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc failures`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 on success; bad input raises :class:`~alloc.errors.AllocError`, which
        :func:`alloc.cli.main` turns into status 2.
    """
    from ..controllability.failures import analyse_failures, failure_combinations
    from ..controllability.rms import analyse
    from ..runtime.files import AtomicWriter

    plant, aero = load_plant_arg(args)
    req = requirements_from_args(args)
    writer = AtomicWriter(args.out)
    n_cases = len(failure_combinations(plant, args.order))
    with sweep_executor(args.executor, None, args.scheduler) as ex, \
            stage("failure cases", n_cases, unit="case", quiet=args.quiet) as done:
        nominal_rms = analyse(plant, req)
        if args.no_directional:
            nominal_rms = dataclasses.replace(nominal_rms, skip_directional=True)
        analysis = analyse_failures(plant, req, order=args.order, rms=nominal_rms, map=partial(ex.map, progress=done.update),
                                    directional=not args.no_directional)
    nominal, rows = analysis.nominal, analysis.rows()
    note = REPORT_UNITS_NOTE + ("; hover_violation and acai are distances in the space of these channels "
                                "(unscaled, so in their mixed units)")
    data = analysis.to_dict() | {"plant": plant_record(plant, aero), "requirements": requirements_si(nominal.requirements),
                                 "units": units_field(nominal.channels, note=note)}

    def cases_figure(path) -> None:
        from .. import plots

        plots.plot_failure_cases(rows, path,
                                 title=f"{plant_label(plant)}: rotor failures against the RMS ({', '.join(nominal.channels)}), worst first")

    report = Report(files=[JsonFile("failures.json", data), CsvFile("failures.csv", analysis.csv_rows()),
                           Figure("failures.png", cases_figure)],
                    lines=lambda: _console(plant, aero, analysis, rows, args.order), replaces=FIGURES)
    return emit(report, writer, quiet=args.quiet, figures=not args.no_figures)


def _console(plant, aero, analysis, rows: list[dict], order: int) -> list[str]:
    """The set-up, the table of cases (``rows``, worst first), what each column means and why any verdict is undecided."""
    from ..controllability.verdicts import verdict_word

    nominal = analysis.nominal
    table = [[r["case"], "yes" if r["hover_possible"] else f"LOST by {r['hover_distance']:.3g}",
              verdict_word(r["controllable"]), f"{r['required_scale']:.3f}", f"{r['disturbance_scale']:.3f}",
              _directional_cell(r), verdict_word(r["grid_controllable"]), f"{r['acai']:+.4g}",
              f"{r['mean_margin']:.3f}" if r["hover_possible"] else "-", f"{r['min_margin']:.3f}" if r["hover_possible"] else "-",
              f"{r['failure_percent']:.2f} %"] for r in rows]
    lines = [f"plant {plant_label(plant)}, {tilts_text(plant)}; {aero.describe()}",
             f"plant {plant.name}, {len(analysis.cases)} failure cases (order {order}), {nominal.n_directions:,} directions, "
             f"channels {', '.join(nominal.channels)}",
             table_text(table, ["case", "hover", "controllable (exact)", "required scale", "disturbance scale",
                                "directional: min m (certified)", "grid eq. 31", "ACAI",
                                "mean(m) grid", "min(m) grid", "failure grid"]),
             "controllable (exact): required scale >= 1, every disturbance with every maneuver inside the failed AMS "
             "(exact for the disturbance points); directional: eq. 31 along every direction, the certified interval on "
             "min m; grid eq. 31 and the grid columns: the paper's eq. 32 on the query directions (sampled; failure: share of the "
             "scaled-sphere directions); LOST by: the "
             "Euclidean distance from hover to the failed AMS (= -ACAI; failures.json keeps the facet excess as hover_violation)"]
    return lines + [f"undecided: {reason}" for reason in sorted({r["verdict_reason"] for r in rows if r["verdict_reason"]})]


def _directional_cell(row: dict) -> str:
    """``no [-0.4248, -0.4248]``: the certified verdict with its interval on min m (``no`` alone for a lost hover)."""
    from ..controllability.verdicts import verdict_word

    interval = row["directional_min_margin"]
    word = verdict_word(row["directional_controllable"])
    return word if interval is None else f"{word} [{interval[0]:.4f}, {interval[1]:.4f}]"
