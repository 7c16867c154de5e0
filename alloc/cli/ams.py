"""``alloc ams``: the attainable moment set of a plant's rotors at hover."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..errors import AllocError
from ._args import DEFAULT_PLANT, plant_arg, positive_int
from ._emit import Report, emit, file_writers
from ._files import Figure, JsonFile
from ._formatting import table_text
from ._plants import load_plant_arg, plant_label, plant_record, tilts_text
from ._sets import channel_names, load_set_arg, set_record
from ._units import ROTOR_INPUT_UNIT, units_field

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc ams`` and its options to the command's sub-parsers."""
    am = sub.add_parser("ams", help="attainable moment set of a plant's rotors at hover, or of a set file",
                        description="B, facets and the extent of the AMS along each channel; with --figure, the AMS drawn "
                        "as QCAT's vview does (a 3-D view for k = 3 and the exact section in every channel-pair plane), "
                        "with the demands each of --allocators meets.")
    plant_arg(am)
    am.set_defaults(plant=None)  # to tell a --plant given from the default (evtol8), which --set replaces
    am.add_argument("--set", metavar="NAME_OR_FILE",
                    help="a set file (.json, .mat, .csv) or built-in set (alloc sets) instead of a plant's hover AMS")
    am.add_argument("--channels", nargs="+", default=None, metavar="C", help="channels of a plant's AMS (default all four)")
    am.add_argument("--out", type=Path, metavar="FILE",
                    help="also write the set as a JSON set file (for alloc verify --set): B per u = omega^2 [rad^2/s^2], "
                    "channels in SI, origin at hover, with a units field")
    am.add_argument("--figure", type=Path, metavar="FILE.png",
                    help="draw the AMS: a 3-D view (k = 3) and its exact section in each channel-pair plane")
    am.add_argument("--allocators", nargs="+", default=(), metavar="METHOD",
                    help="with --figure: shade the demands each allocator meets in every section (e.g. pinv cgi wls)")
    am.add_argument("--grid", type=positive_int, default=161, metavar="N",
                    help="with --allocators: N x N demands per section (default 161)")
    return am


def run(args: argparse.Namespace) -> int:
    """Run ``alloc ams`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc ams`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 on success; bad input raises :class:`~alloc.errors.AllocError`, which
        :func:`alloc.cli.main` turns into status 2.
    """
    if args.allocators and args.figure is None:
        raise AllocError("--allocators draws into the figure: give --figure FILE.png too")
    if args.figure is not None and args.figure.suffix.lower() != ".png":
        raise AllocError(f"--figure {str(args.figure)!r} must end in .png")
    if args.set is not None:
        given = [flag for flag, value in (("--plant", args.plant), ("--tilt-deg", args.tilt_deg), ("--channels", args.channels))
                 if value is not None]
        if given:
            raise AllocError(f"{', '.join(given)} applies to a plant; --set {args.set!r} is a set with its own rows: drop "
                             f"{' and '.join(given)}")
    # a bad --out is refused before the table; one writer per folder (its lock is held for the whole run)
    writers = file_writers([(path, endings) for path, endings in ((args.out, None), (args.figure, ("png",))) if path is not None])
    if args.allocators:
        from ..allocation.registry import check_method

        for method in args.allocators:
            check_method(method)
    if args.set is not None:
        ams, channels, label, record, lines = _set_summary(args)
    else:
        ams, channels, label, record, lines = _plant_summary(args)
    files: list = []
    if args.out is not None:
        files.append(JsonFile(args.out.name, record, provenance=False, target=args.out))
    if args.figure is not None:
        reaches, reach_lines = _reaches(args, ams, channels)
        lines += reach_lines

        def draw(path) -> None:
            from .. import plots

            plots.plot_ams(ams, path, channels=channels, reaches=reaches,
                           title=f"attainable moment set of {label} (k = {ams.k}, m = {ams.m})")

        files.append(Figure(args.figure.name, draw, target=args.figure))
    return emit(Report(files=files, lines=lines), writers)


def _extent_and_acai_lines(ams, channels, what: str, note: str = "") -> list[str]:
    """The extent of the set along each channel from ``what`` (its origin), and its ACAI in both conventions."""
    from ..allocation import acai
    from ..rays import boundary_scale

    eye = np.eye(ams.k)
    up, down = boundary_scale(ams, eye), boundary_scale(ams, -eye)
    rows = [[c, f"{-down[i]:+.6g}", f"{up[i]:+.6g}"] for i, c in enumerate(channels)]
    return [f"extent from {what} along each channel{note}:", table_text(rows, ["channel", "min", "max"]),
            f"ACAI (signed distance from {what} to the boundary, channel units, unscaled): {acai(ams):+.6g} "
            f"(Du et al.'s convention: {acai(ams, convention='du'):+.6g})"]


def _set_summary(args: argparse.Namespace):
    """The set of ``--set``: the set, its channels, its label, the set-file record and the printed summary."""
    ams, path = load_set_arg(args.set)
    channels = channel_names(ams)
    lines = [f"set {args.set} ({path}): k = {ams.k}, m = {ams.m}, {ams.n_facets} facets, volume {ams.volume:.6g}",
             "B (rows: " + ", ".join(channels) + "):",
             np.array2string(ams.B, precision=5, suppress_small=True, max_line_width=160),
             *_extent_and_acai_lines(ams, channels, "the origin")]
    record = ({"description": f"the set {args.set}, written by alloc ams"} | ams.to_dict()
              | {"channels": list(channels), "set_file": set_record(args.set, path)})
    return ams, channels, f"set {args.set}", record, lines


def _plant_summary(args: argparse.Namespace):
    """A plant's hover AMS: the set, its channels, its label, the set-file record and the printed summary."""
    from ..aircraft import effectiveness_matrix, hover_ams
    from ..aircraft.channels import check_channels

    if args.plant is None:
        args.plant = DEFAULT_PLANT
    plant, _ = load_plant_arg(args, aerodynamics=False)
    channels = check_channels(args.channels if args.channels is not None else ["n_z", "p_dot", "q_dot", "r_dot"])
    ams = hover_ams(plant, None, channels)
    B = effectiveness_matrix(plant, None, channels)
    tilt_text = ("the file's " if args.tilt_deg is None else "") + tilts_text(plant)
    lines = [f"plant {plant_label(plant)}, {tilt_text}: {ams.n_facets} facets, volume {ams.volume:.6g}",
             "B per unit omega_max^2 (rows: " + ", ".join(channels) + "):",
             np.array2string(B * plant.omega_max_rad_s**2, precision=5, suppress_small=True, max_line_width=160),
             *_extent_and_acai_lines(ams, channels, "hover", " (n_z as deviation from 1; rad/s^2)")]
    description = (f"{plant.name} hover AMS ({tilt_text}): channels ({', '.join(channels)}) per rotor input u = omega^2 in "
                   f"[omega_min^2, omega_max^2] rad^2/s^2, origin at hover; made by alloc ams")
    record = {"description": description} | ams.to_dict() | {
        "channels": list(channels), "plant": plant_record(plant),
        "units": units_field(channels, u=ROTOR_INPUT_UNIT, note="B maps u to the channels; origin and every moment absolute")}
    return ams, tuple(channels), f"plant {plant_label(plant)} at hover", record, lines


def _reaches(args: argparse.Namespace, ams, channels) -> tuple[dict[tuple[int, int], list], list[str]]:
    """The demands each of ``--allocators`` meets in every channel-pair section, and one printed line per allocator and pair."""
    from ..allocation.plane_reach import plane_reach
    from ..allocation.scaling import inputs_per_unit
    from ..geometry.sections import plane_section

    # the allocators run on the same set of moments with inputs divided by the largest |u_max|: a plant's u = ω²
    # reaches 1e6 and weighted least squares is not scale-invariant (alloc compare --plant does the same)
    unit_ams = inputs_per_unit(ams)
    reaches: dict[tuple[int, int], list] = {}
    for i in range(ams.k):
        for j in range(i + 1, ams.k):
            poly = plane_section(ams, i, j)
            pad = 0.04 * float(np.max(np.abs(poly)))
            extent = (poly[:, 0].min() - pad, poly[:, 0].max() + pad, poly[:, 1].min() - pad, poly[:, 1].max() + pad)
            reaches[(i, j)] = [plane_reach(unit_ams, (i, j), extent, method=m, n=args.grid) for m in args.allocators]
    lines = [f"{r.method} meets {100 * r.met_fraction:.1f} % of the {channels[i]}–{channels[j]} section ({args.grid} x {args.grid} grid)"
             for (i, j), rows in reaches.items() for r in rows]
    return reaches, lines
