"""``alloc simulate``: a demand sequence allocated frame by frame under position and rate limits."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..errors import AllocError
from ._args import DEFAULT_CHANNELS, finite_float, option_arg, output_args, parse_options, set_source_args
from ._emit import Report, emit
from ._files import ArraysFile, CsvFile, Figure, JsonFile
from ._sets import channel_names, input_record, set_from_args, set_units
from ._units import units_field

__all__ = ["FIGURES", "add_parser", "parse_options", "run"]

#: The figure ``alloc simulate`` writes (removed from --out by a run with ``--no-figures``).
FIGURES: tuple[str, ...] = ("simulate.png",)


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc simulate`` and its options to the command's sub-parsers."""
    p = sub.add_parser(
        "simulate",
        help="allocate a demand sequence frame by frame under position and rate limits",
        description="Each frame's demand is allocated within that frame's limits: the position limits intersected with "
        "the last command plus or minus its rate limit times dt (QCAT's alloc_sim semantics; WLS hot-started from the "
        "last frame).  Writes u(t), achieved(t), error(t) and status per frame, with the settings and provenance.",
    )
    set_source_args(p)
    p.add_argument("--method", required=True, metavar="M", help="the allocator (alloc compare --help lists them)")
    option_arg(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--demands", type=Path, metavar="FILE", help="the demand sequence: a .json/.csv/.npy file of T rows of k numbers")
    src.add_argument("--sequence", choices=("doublet", "ramp"), help="a built-in sequence on one channel (with --channel, --amplitude)")
    p.add_argument("--channel", metavar="C", help="with --sequence: the channel excited, by name or index (default the first)")
    p.add_argument("--amplitude", type=finite_float, metavar="A", help="with --sequence: its amplitude, channel units (required)")
    p.add_argument("--duration", type=finite_float, default=3.0, metavar="S", help="with --sequence: seconds (default 3)")
    p.add_argument("--dt", type=finite_float, default=0.01, metavar="S", help="frame time, seconds (default 0.01)")
    rates = p.add_mutually_exclusive_group(required=True)
    rates.add_argument("--rate-limits", type=finite_float, nargs="+", metavar="R",
                       help="rate limit per effector in units of u per second: one value for all, or m values")
    rates.add_argument("--range-per-s", type=finite_float, metavar="F",
                       help="rate limit of each effector as F times its range (u_max - u_min) per second")
    output_args(p, "simulate-out", quiet="no summary")
    return p


def _channel_index(text: str | None, channels: list[str]) -> int:
    if text is None:
        return 0
    if text in channels:
        return channels.index(text)
    if text.isdigit() and int(text) < len(channels):
        return int(text)
    raise AllocError(f"--channel {text!r} is not one of the set's channels ({', '.join(channels)}) or an index 0..{len(channels) - 1}")


def run(args: argparse.Namespace) -> int:
    """Run ``alloc simulate``: write ``simulate.json``, ``.csv``, ``.npz`` and the figure; returns 0.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc simulate``.
    """
    from ..allocation.rate import simulate
    from ..allocation.registry import check_method
    from ..allocation.scaling import inputs_per_unit
    from ..allocation.sequences import demand_sequence
    from ..runtime.files import AtomicWriter, load_rows

    check_method(args.method)
    options = parse_options(args.option)
    if args.sequence is None and (args.channel is not None or args.amplitude is not None):
        raise AllocError("--channel and --amplitude shape a --sequence; a --demands file gives its own rows")
    if args.sequence is not None and args.amplitude is None:
        raise AllocError(f"--sequence {args.sequence} needs --amplitude (channel units)")
    ams, source = set_from_args(args)
    if args.set is not None:
        channels = list(channel_names(ams))
        units = set_units(args, ams)
    else:
        channels = list(args.channels if args.channels is not None else DEFAULT_CHANNELS)
        # a rotor's u = ω² reaches 1e6: allocate in u / max u_max (the same set of moments), as alloc compare does
        ams = inputs_per_unit(ams)
        source += ", inputs as u / u_max"
        units = units_field(channels, u="omega^2/omega_max^2", note="B maps u to the channels; every moment relative to hover")
    if args.demands is not None:
        demands = load_rows(args.demands, what="demands", key="demands")
        sequence = {"file": str(args.demands)}
    else:
        channel = _channel_index(args.channel, channels)
        demands = demand_sequence(args.sequence, ams.k, channel, args.amplitude, duration=args.duration, dt=args.dt)
        sequence = {"name": args.sequence, "channel": channels[channel], "amplitude": args.amplitude, "duration_s": args.duration}
    if demands.ndim != 2 or demands.shape[1] != ams.k:
        raise AllocError(f"the demands have shape {demands.shape}; expected T rows of k = {ams.k} numbers")
    if args.rate_limits is not None:
        rate = np.asarray(args.rate_limits, dtype=float)
        if rate.size == 1:
            rate = np.full(ams.m, rate[0])
        elif rate.size != ams.m:
            raise AllocError(f"--rate-limits takes one value or m = {ams.m} values; got {rate.size}")
    else:
        if not args.range_per_s > 0:
            raise AllocError(f"--range-per-s must be positive; got {args.range_per_s}")
        rate = args.range_per_s * (ams.u_max - ams.u_min)
    writer = AtomicWriter(args.out)  # checks the folder before the run
    result = simulate(ams, demands, method=args.method, rate_limits=rate, dt=args.dt, options=options)
    n_met = int(np.count_nonzero(result.status == "met"))
    settings = {"method": args.method, "options": options, "dt_s": args.dt, "rate_limits_u_per_s": rate.tolist(),
                "sequence": sequence, "n_frames": int(demands.shape[0]), "n_met": n_met,
                "max_error": float(np.max(result.error)) if result.error.size else None}
    data = {"set": source, "input": input_record(args), "channels": channels, "units": units, "settings": settings,
            "demands": demands.tolist()} | result.to_dict()
    rows = [["t_s"] + [f"u{j + 1}" for j in range(ams.m)] + [f"demand_{c}" for c in channels]
            + [f"achieved_{c}" for c in channels] + ["error", "status"]]
    rows += [[float(result.t[i]), *map(float, result.u[i]), *map(float, demands[i]), *map(float, result.achieved[i]),
              float(result.error[i]), result.status[i]] for i in range(demands.shape[0])]

    def arrays(fh) -> None:
        np.savez_compressed(fh, demands=demands, t=result.t, u=result.u, achieved=result.achieved, error=result.error,
                            status=result.status.astype(str), lower=result.lower, upper=result.upper)

    def figure(path) -> None:
        from .. import plots
        from ..rays import boundary_scale

        eye = np.eye(ams.k)
        extents = np.maximum(boundary_scale(ams, eye), boundary_scale(ams, -eye))
        plots.plot_simulation(result, demands, path, channels=channels, extents=extents,
                              title=f"{args.method} on {source}: {n_met} of {demands.shape[0]} frames met, dt {args.dt:g} s")

    def console() -> list[str]:
        return [f"{source}: {args.method}, {demands.shape[0]} frames of {args.dt:g} s; {n_met} met, "
                f"largest error {float(np.max(result.error)):.3g}"]

    report = Report(files=[JsonFile("simulate.json", data), CsvFile("simulate.csv", rows), ArraysFile("simulate.npz", arrays),
                           Figure("simulate.png", figure)], lines=console, replaces=FIGURES)
    return emit(report, writer, quiet=args.quiet, figures=not args.no_figures)
