"""``alloc uncertainty``: Monte Carlo of the margins over the plant's parameter uncertainty."""

from __future__ import annotations

import argparse
from functools import partial

from ..errors import AllocError
from ._args import executor_args, output_args, plant_arg, positive_int, requirements_arg, seed_int
from ._emit import Report, emit
from ._execution import stage, sweep_executor
from ._files import ArraysFile, Figure, JsonFile
from ._formatting import table_text
from ._plants import load_plant_arg, plant_label, plant_record, requirements_from_args, requirements_si, tilts_text
from ._units import REPORT_UNITS_NOTE, units_field

__all__ = ["FIGURES", "add_parser", "run"]

#: The figures ``alloc uncertainty`` writes (a run that does not write one removes the earlier run's copy).
FIGURES: tuple[str, ...] = ("uncertainty.png",)


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc uncertainty`` and its options to the command's sub-parsers."""
    un = sub.add_parser(
        "uncertainty",
        help="probabilistic controllability: Monte Carlo of the RMS/AMS margins over the plant's parameter uncertainty",
        description="Samples the plant file's [uncertainty] (Latin hypercube or scrambled Sobol), recomputes RMS and AMS per "
        "sample, and reports per direction P(m >= 0) and the metrics' distribution with its Monte Carlo error.  "
        "A plant without an [uncertainty] table has nothing to sample and is refused.",
    )
    plant_arg(un)
    requirements_arg(un)
    un.add_argument("--samples", type=int, default=200, metavar="N", help="number of samples (default 200)")
    un.add_argument("--seed", type=seed_int, default=0, metavar="S", help="seed of the sampler (default 0)")
    un.add_argument("--sampler", choices=("lhs", "sobol"), default="lhs", help="Latin hypercube (default) or scrambled Sobol")
    un.add_argument("--directional", action="store_true",
                    help="also certify every sample's directional verdict (eq. 31 over every direction; 1-10 s a sample "
                    "in 4-D, under 1 s in most 3-D cases); without it that verdict is reported as not computed")
    executor_args(un, default="process", what="the samples")
    un.add_argument("--workers", type=positive_int, metavar="N", help="worker processes, an integer >= 1 (default: one per core)")
    output_args(un, "uncertainty-out")
    return un


def run(args: argparse.Namespace) -> int:
    """Run ``alloc uncertainty`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc uncertainty`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 on success; bad input raises :class:`~alloc.errors.AllocError`, which
        :func:`alloc.cli.main` turns into status 2.
    """
    import time

    from ..controllability.uncertainty import (
        METRICS,
        analyse_uncertainty,
        check_samples_size,
        check_uncertain,
    )
    from ..runtime.files import AtomicWriter

    plant, aero = load_plant_arg(args)
    check_uncertain(plant)
    req = requirements_from_args(args)
    if args.samples < 1:
        raise AllocError(f"--samples must be a positive number; got {args.samples}")
    check_samples_size(req, args.samples)  # refused before any stage starts
    if args.executor == "serial" and args.workers not in (None, 1):
        raise AllocError(f"--workers {args.workers} needs --executor process or dask; --executor serial runs one sample at a time")
    writer = AtomicWriter(args.out)
    t0 = time.perf_counter()
    with sweep_executor(args.executor, args.workers, args.scheduler) as ex:
        with stage("Monte Carlo samples", args.samples, unit="sample", quiet=args.quiet) as done:
            res = analyse_uncertainty(plant, req, n_samples=args.samples, seed=args.seed, sampler=args.sampler,
                                      map=partial(ex.map, progress=done.update), directional=args.directional)
        kind, workers = ex.kind, ex.workers
    elapsed = time.perf_counter() - t0
    summary = res.to_dict() | {"executor": kind, "workers": workers, "timings": {"total": elapsed}}
    summary |= {"plant": plant_record(plant, aero), "requirements": requirements_si(req), "units": units_field(req.channels, note=REPORT_UNITS_NOTE)}

    def uncertainty_figure(path) -> None:
        from .. import plots

        plots.plot_uncertainty(
            {"P(controllable), exact": res.convergence("controllable"), "mean required_scale (exact)": res.convergence("required_scale"),
             "P(eq. 31 on the grid)": res.convergence("grid_controllable"),
             "mean of min(m)": res.convergence("min_margin")},
            res.probability, path,
            title=f"{plant_label(plant)}: {res.n_samples} {args.sampler} samples of {', '.join(sorted(plant.uncertainty))}",
            n_samples=res.n_samples,
        )

    def console() -> list[str]:
        rows = []
        verdicts = summary["verdicts"]
        for name in METRICS:
            m = summary[name]
            q = m["quantiles_5_50_95"]
            v = verdicts.get(name)  # a proportion: its Wilson interval, not a standard error
            spread = f"{m['mc_standard_error']:.2g}" if v is None else (
                "-" if v["wilson_interval"] is None else f"Wilson [{v['wilson_interval'][0]:.3g}, {v['wilson_interval'][1]:.3g}]")
            rows.append([name, f"{m['mean']:.4g}", spread, f"{q[0]:.4g}", f"{q[1]:.4g}", f"{q[2]:.4g}"])
        lo, hi = summary["min_direction_probability_wilson_interval"]
        return [f"plant {plant_label(plant)}, {tilts_text(plant)}; {aero.describe()}",
                f"plant {plant.name}, {res.n_samples} samples ({args.sampler}, seed {args.seed}), {kind} executor with "
                f"{workers} worker(s), {elapsed:.2f} s",
                table_text(rows, ["metric", "mean", "MC std err (proportions: Wilson interval, z = 2)", "5 %", "50 %", "95 %"]),
                f"directions with P(m >= 0) < 1: {summary['directions_with_probability_below_1']} of {summary['n_directions']}; "
                f"lowest P = {summary['min_direction_probability']:.3f} (Wilson [{lo:.3g}, {hi:.3g}])",
                *verdict_lines(verdicts)]

    report = Report(files=[JsonFile("uncertainty.json", summary), ArraysFile("uncertainty.npz", res.to_npz),
                           Figure("uncertainty.png", uncertainty_figure)], lines=console, replaces=FIGURES)
    return emit(report, writer, quiet=args.quiet, figures=not args.no_figures)


#: How each verdict is named on its line (what it proves, in short).
_VERDICT_LABELS: dict[str, str] = {
    "controllable": "P(controllable) (D ⊕ M inside the AMS, exact for the points)",
    "directional_controllable": "P(directional_controllable) (eq. 31 over every direction, certified)",
    "grid_controllable": "P(grid_controllable) (eq. 31 on the query grid, sampled)",
}


def verdict_lines(verdicts: dict) -> list[str]:
    """One line per verdict: successes of the decided samples, the Wilson interval, the undecided count."""
    lines = []
    for name in ("controllable", "directional_controllable", "grid_controllable"):
        v = verdicts.get(name)
        if v is None:
            lines.append(f"{_VERDICT_LABELS[name]}: not computed (--directional certifies every sample)")
            continue
        interval = "" if v["wilson_interval"] is None else (
            f" = {v['probability']:.3g}, Wilson [{v['wilson_interval'][0]:.3g}, {v['wilson_interval'][1]:.3g}]")
        lines.append(f"{_VERDICT_LABELS[name]}: {v['successes']} of {v['decided_samples']} decided samples{interval}"
                     f"; {v['undecided_samples']} undecided (failed trims or an interval straddling 0)")
    return lines
