"""``alloc trim``: trim over the boundary of the airspeed envelope (Söpper et al. 2021, eq. 10)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..errors import AllocError
from ._common import check_rows_output, plant_arg, rows_output

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc trim`` and its options to the command's sub-parsers."""
    t = sub.add_parser(
        "trim",
        help="trim a plant over the boundary of its airspeed envelope (paper eq. 10)",
        description="Pitch, roll and total thrust at each boundary point of the airspeed envelope in the control frame.",
    )
    plant_arg(t)
    t.add_argument("--envelope", choices=("cuboid", "ellipsoid"), default="cuboid", help="envelope shape (default cuboid)")
    t.add_argument("--limits", nargs=3, type=float, default=[8.0, 8.0, 3.0], metavar=("U", "V", "W"), help="|u|, |v|, |w| limits or semi-axes [m/s] (default 8 8 3)")
    t.add_argument("--counts", nargs=3, type=int, default=[5, 5, 5], metavar=("NU", "NV", "NW"), help="grid points per axis (default 5 5 5: 98 points)")
    t.add_argument("--out", type=Path, metavar="FILE", help="write .json or .csv (by its ending); default: CSV to stdout")
    return t


def run(args: argparse.Namespace) -> int:
    """Run ``alloc trim`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc trim`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 when every point trimmed, 1 when some did not (they are listed in the status column).
    """
    from ..aircraft import (
        cuboid_boundary_points,
        ellipsoid_boundary_points,
        load_plant,
        trim,
    )

    check_rows_output(args.out, "csv")  # a bad --out is refused before any work
    plant = load_plant(args.plant)
    lim = np.array(args.limits)
    if np.any(lim <= 0):
        raise AllocError(f"--limits must be positive; got {args.limits}")
    if args.envelope == "cuboid":
        v = cuboid_boundary_points(-lim, lim, args.counts)
    else:
        v = ellipsoid_boundary_points(lim, args.counts)
    r = trim(plant, v)
    columns = {
        "u_C": v[:, 0],
        "v_C": v[:, 1],
        "w_C": v[:, 2],
        "theta_deg": np.degrees(r.theta),
        "phi_deg": np.degrees(r.phi),
        "thrust_N": r.thrust,
        "n_z": r.thrust / plant.weight_n,
        "alpha_deg": np.degrees(r.alpha),
        "beta_deg": np.degrees(r.beta),
        "residual_N": r.residual,
        "status": r.status,
    }
    rows_output(args.out, columns, "csv")
    bad = int(np.count_nonzero(~r.converged))
    if bad:
        print(f"alloc: {bad} of {v.shape[0]} points did not trim (see the status column)", file=sys.stderr)
    return 1 if bad else 0
