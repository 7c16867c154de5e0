"""``alloc uncertainty``: Monte Carlo of the margins over the plant's parameter uncertainty."""

from __future__ import annotations

import argparse
from functools import partial

from ..errors import AllocError
from ._common import (
    REPORT_UNITS_NOTE,
    executor_args,
    load_plant_arg,
    output_args,
    plant_arg,
    plant_label,
    plant_record,
    positive_int,
    report_json,
    requirements_arg,
    requirements_from_args,
    requirements_si,
    seed_int,
    stage,
    sweep_executor,
    table_text,
    tilts_text,
    units_field,
    written_lines,
)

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
                                      map=partial(ex.map, progress=done.update))
        kind, workers = ex.kind, ex.workers
    elapsed = time.perf_counter() - t0
    summary = res.to_dict() | {"executor": kind, "workers": workers, "seconds": elapsed}
    summary |= {"plant": plant_record(plant, aero), "requirements": requirements_si(req), "units": units_field(req.channels, note=REPORT_UNITS_NOTE)}
    with writer:  # commits on success, removes the staged files on any error
        writer.discard(*FIGURES)  # those not written below
        writer.write_text("uncertainty.json", report_json(summary))
        with open(writer.path("uncertainty.npz"), "wb") as fh:
            res.to_npz(fh)
        if not args.no_figures:
            from .. import plots

            plots.plot_uncertainty(
                {"P(controllable), exact": res.convergence("controllable"), "mean required_scale (exact)": res.convergence("required_scale"),
                 "P(eq. 31 on the grid)": res.convergence("grid_controllable"),
                 "mean of min(m)": res.convergence("min_margin")},
                res.probability, writer.path("uncertainty.png"),
                title=f"{plant_label(plant)}: {res.n_samples} {args.sampler} samples of {', '.join(sorted(plant.uncertainty))}",
                n_samples=res.n_samples,
            )
    if not args.quiet:
        rows = []
        for name in METRICS:
            m = summary[name]
            q = m["quantiles_5_50_95"]
            rows.append([name, f"{m['mean']:.4g}", f"{m['mc_standard_error']:.2g}", f"{q[0]:.4g}", f"{q[1]:.4g}", f"{q[2]:.4g}"])
        print(f"plant {plant_label(plant)}, {tilts_text(plant)}; {aero.describe()}")
        print(f"plant {plant.name}, {res.n_samples} samples ({args.sampler}, seed {args.seed}), {kind} executor with {workers} worker(s), {elapsed:.2f} s")
        print(table_text(rows, ["metric", "mean", "MC std err", "5 %", "50 %", "95 %"]))
        print(f"directions with P(m >= 0) < 1: {summary['directions_with_probability_below_1']} of {summary['n_directions']}; "
              f"lowest P = {summary['min_direction_probability']:.3f}")
        for line in written_lines(writer):
            print(line)
    return 0
