"""``alloc ams``: the attainable moment set of a plant's rotors at hover."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ._common import (
    ROTOR_INPUT_UNIT,
    dumps,
    load_plant_arg,
    output_file,
    plant_arg,
    plant_label,
    plant_record,
    table_text,
    tilts_text,
    units_field,
)

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc ams`` and its options to the command's sub-parsers."""
    am = sub.add_parser("ams", help="attainable moment set of a plant's rotors at hover", description="B, facets and the extent of the hover AMS along each channel.")
    plant_arg(am)
    am.add_argument("--channels", nargs="+", default=["n_z", "p_dot", "q_dot", "r_dot"], metavar="C", help="channels (default all four)")
    am.add_argument("--out", type=Path, metavar="FILE",
                    help="also write the set as a JSON set file (for alloc verify --set): B per u = omega^2 [rad^2/s^2], "
                    "channels in SI, origin at hover, with a units field")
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
    from ..aircraft import effectiveness_matrix, hover_ams
    from ..aircraft.channels import check_channels
    from ..rays import boundary_scale

    writer = None if args.out is None else output_file(args.out)  # a bad --out is refused before the table
    plant, _ = load_plant_arg(args, aerodynamics=False)
    channels = check_channels(args.channels)
    ams = hover_ams(plant, None, channels)
    B = effectiveness_matrix(plant, None, channels)
    eye = np.eye(len(channels))
    up, down = boundary_scale(ams, eye), boundary_scale(ams, -eye)
    tilt_text = ("the file's " if args.tilt_deg is None else "") + tilts_text(plant)
    print(f"plant {plant_label(plant)}, {tilt_text}: {ams.n_facets} facets, volume {ams.volume:.6g}")
    print("B per unit omega_max^2 (rows: " + ", ".join(channels) + "):")
    print(np.array2string(B * plant.omega_max_rad_s**2, precision=5, suppress_small=True, max_line_width=160))
    rows = [[c, f"{-down[i]:+.6g}", f"{up[i]:+.6g}"] for i, c in enumerate(channels)]
    print("extent from hover along each channel (n_z as deviation from 1; rad/s^2):")
    print(table_text(rows, ["channel", "min", "max"]))
    from ..allocation import acai

    print(f"ACAI (signed distance from hover to the boundary, channel units, unscaled): {acai(ams):+.6g} "
          f"(Du et al.'s convention: {acai(ams, convention='du'):+.6g})")
    if writer is not None:
        description = (f"{plant.name} hover AMS ({tilt_text}): channels ({', '.join(channels)}) per rotor input u = omega^2 in "
                       f"[omega_min^2, omega_max^2] rad^2/s^2, origin at hover; made by alloc ams")
        with writer:
            writer.write_text(args.out.name, dumps({"description": description} | ams.to_dict() | {
                "channels": list(channels), "plant": plant_record(plant),
                "units": units_field(channels, u=ROTOR_INPUT_UNIT, note="B maps u to the channels; origin and every moment absolute")}))
        print(f"wrote {args.out}")
    return 0
