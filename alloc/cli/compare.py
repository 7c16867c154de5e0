"""``alloc compare``: every control allocator on one set, side by side (coverage, errors, limits, speed)."""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

from ..errors import AllocError
from ._args import DEFAULT_CHANNELS, option_arg, options_record, output_args, parse_options, positive_int, seed_int, set_source_args
from ._emit import Report, emit
from ._files import ArraysFile, CsvFile, Figure, JsonFile
from ._formatting import table_text
from ._sets import input_record, set_from_args, set_units
from ._units import units_field

__all__ = ["FIGURES", "add_parser", "run"]

#: The figures ``alloc compare`` writes (a run that does not write one removes the earlier run's copy).
FIGURES: tuple[str, ...] = ("compare.png",)


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc compare`` and its options to the command's sub-parsers.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``alloc`` parser's sub-parsers.

    Returns
    -------
    argparse.ArgumentParser
    """
    from ..allocation import ALLOCATOR_METHODS, DEFAULT_METHODS, PRESETS

    names = list(PRESETS) + [name for name in ALLOCATOR_METHODS if name not in PRESETS]

    listing = "; ".join(f"{', '.join(label for label, _ in rec.presets)}: {rec.description} ({rec.source})"
                        for rec in ALLOCATOR_METHODS.values() if rec.presets)
    p = sub.add_parser(
        "compare",
        help="compare control allocators on one set (coverage of the AMS, errors, limits, speed)",
        description="Classic control allocators (pseudo-inverse clip/scale, redistributed pseudo-inverse, cascaded "
        "generalized inverse, weighted least squares) beside direct allocation on one set: the share of the AMS each "
        f"reaches, the moment errors on demands inside and outside the AMS, limit violations and time per demand.  "
        f"Allocators: {listing}.",
    )
    set_source_args(p)
    p.add_argument("--methods", nargs="+", metavar="M", choices=names,
                   help=f"allocators, each a preset or a method with its default options, from: {', '.join(names)} "
                   f"(default: {' '.join(DEFAULT_METHODS)}, unless --spec gives the line-up)")
    option_arg(p, scope="; with one allocator KEY=VALUE, with several LABEL.KEY=VALUE (the label of --methods or of a "
               "--spec table), e.g. daisy.groups=[[0,1],[2,3]]")
    p.add_argument("--spec", type=Path, metavar="FILE",
                   help="a TOML file of allocators, one table per label: method = \"...\" (a method or preset; default "
                   "the label) and the method's options, e.g. [wls-heavy] method = \"wls\" gamma = 1e8; its allocators "
                   "follow those of --methods")
    p.add_argument("--demands", type=positive_int, default=10_000, metavar="N", help="demands inside and outside the AMS (default 10000)")
    p.add_argument("--directions", type=positive_int, default=2000, metavar="N", help="directions of the Monte-Carlo coverage (default 2000)")
    p.add_argument("--seed", type=seed_int, default=0, metavar="S", help="seed of every random draw (default 0)")
    output_args(p, "compare-out", quiet="no table")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``alloc compare``: write ``compare.json``, ``.csv``, ``.npz`` and the figure; returns 0.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc compare``.
    """
    from ..allocation import compare_allocators
    from ..runtime.files import AtomicWriter

    specs = lineup(args)  # refusals of the line-up before any work
    ams, source = set_from_args(args)
    if args.set is not None:
        channels = None if ams.channels is None else list(ams.channels)
        units = set_units(args, ams)
    else:
        from ..allocation.scaling import inputs_per_unit

        channels = list(args.channels if args.channels is not None else DEFAULT_CHANNELS)
        # Rotor inputs u = ω² reach 4e5 with B ~ 1e-5: weighted least squares (like QCAT's wls_alloc) is not
        # scale-invariant, so compare in u / u_max (the same set of moments; rotor8's units).
        ams = inputs_per_unit(ams)
        source += ", inputs as u / u_max"
        units = units_field(channels, u="omega^2/omega_max^2", note="B maps u to the channels; the set's origin and every moment absolute")
    writer = AtomicWriter(args.out)  # checks the folder before the run
    result = compare_allocators(ams, methods=specs, n_demands=args.demands, seed=args.seed, n_directions=args.directions)
    settings = {"allocators": {s.label: {"method": s.method, "options": options_record(s.options)} for s in specs},
                "spec_file": _spec_record(args.spec)}
    data = result.to_dict() | {"set": source, "input": input_record(args), "channels": channels, "units": units, "settings": settings}

    def figure(path) -> None:
        from .. import plots

        plots.plot_compare(result, ams, path, channels=channels, title=f"allocators on {source}")

    def console() -> list[str]:
        rows = []
        for r in result.to_csv_rows()[1:]:
            label, _, ratio, exact, se, _, _, in_max, _, out_mean, _, _, viol, sec = r
            rows.append([str(label), f"{100 * ratio:.2f} %", "exact" if exact else f"± {100 * se:.2f} %", f"{in_max:.2e}",
                         f"{out_mean:.3g}", str(viol), f"{1e6 * sec:.2f}"])
        return [f"{source}: k = {ams.k}, m = {ams.m}, {result.n_demands:,} demands inside and outside the AMS, seed {result.seed}",
                table_text(rows, ["allocator", "coverage", "coverage error", "max error inside", "mean error outside",
                                  "limit violations", "µs/demand"])]

    report = Report(files=[JsonFile("compare.json", data), CsvFile("compare.csv", result.to_csv_rows()),
                           ArraysFile("compare.npz", result.to_npz), Figure("compare.png", figure)], lines=console, replaces=FIGURES)
    return emit(report, writer, quiet=args.quiet, figures=not args.no_figures)


def lineup(args: argparse.Namespace) -> list:
    """The allocators of ``--methods``, ``--spec`` and ``--option`` as :class:`~alloc.allocation.AllocatorSpec` s.

    ``--methods`` entries come first (label = the name given), then the
    tables of ``--spec`` in file order; ``--option KEY=VALUE`` applies to the
    only allocator, ``LABEL.KEY=VALUE`` to the one of that label.  Every
    refusal names the allocator (and its method) and the option.
    """
    from ..allocation import DEFAULT_METHODS
    from ..allocation.compare import allocator_spec

    entries: list[tuple[str, str, dict[str, object]]] = []
    methods = args.methods if args.methods is not None else ([] if args.spec is not None else list(DEFAULT_METHODS))
    entries += [(name, name, {}) for name in methods]
    if args.spec is not None:
        entries += _spec_entries(args.spec)
    labels = [label for label, _, _ in entries]
    repeated = sorted({label for label in labels if labels.count(label) > 1})
    if repeated:
        raise AllocError(f"allocator label(s) {', '.join(repeated)} appear twice (in --methods and --spec); labels must be unique")
    for key, value in parse_options(args.option).items():
        label, dot, name = key.rpartition(".")
        if not dot:
            if len(entries) != 1:
                raise AllocError(f"--option {key}=...: there are {len(entries)} allocators ({', '.join(labels)}); "
                                 f"name one as LABEL.{key}=VALUE, or give the options in --spec")
            label, name = labels[0], key
        if label not in labels:
            raise AllocError(f"--option {key}=...: no allocator labelled {label!r}; have: {', '.join(labels)}")
        opts = entries[labels.index(label)][2]
        if name in opts:
            raise AllocError(f"--option {key}=...: option {name!r} of {label!r} is already set (by --spec)")
        opts[name] = value
    specs = []
    for label, name, opts in entries:
        try:
            specs.append(allocator_spec(label, name, opts))
        except AllocError as exc:
            raise type(exc)(f"allocator {label}: {exc}") from None
    return specs


def _spec_entries(path: Path) -> list[tuple[str, str, dict[str, object]]]:
    """``(label, method or preset, options)`` per table of a TOML spec file (see ``--spec``)."""
    import tomllib

    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise AllocError(f"--spec file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise AllocError(f"--spec file {str(path)!r} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise AllocError(f"--spec file {str(path)!r} is not valid TOML: {exc}") from None
    if not data:
        raise AllocError(f"--spec file {str(path)!r} has no allocator tables; expected e.g. [wls-heavy] method = \"wls\" gamma = 1e8")
    out = []
    for label, table in data.items():
        if not isinstance(table, dict):
            raise AllocError(f"--spec file {str(path)!r}: {label!r} is a {type(table).__name__}; expected a table "
                             f"[{label}] with method = \"...\" and the method's options")
        options = dict(table)
        method = options.pop("method", label)
        if not isinstance(method, str):
            raise AllocError(f"--spec file {str(path)!r}: [{label}] method must be a string; got {method!r}")
        out.append((label, method, options))
    return out


def _spec_record(path: Path | None) -> dict[str, object] | None:
    """The spec file by path and SHA-256 (None without ``--spec``)."""
    if path is None:
        return None
    return {"file": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}

