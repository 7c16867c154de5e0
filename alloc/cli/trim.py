"""``alloc trim``: trim over the boundary of the airspeed envelope (Söpper et al. 2021, eq. 10)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import AllocError
from ._args import plant_arg
from ._emit import emit, rows_format, rows_report
from ._plants import load_plant_arg, plant_record

if TYPE_CHECKING:
    from ..aircraft.trim import TrimResult

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc trim`` and its options to the command's sub-parsers."""
    t = sub.add_parser(
        "trim",
        help="trim a plant over the boundary of its airspeed envelope (paper eq. 10)",
        description="Pitch, roll and total thrust at each boundary point of the airspeed envelope in the control frame, "
        "and the thrust against what the rotors give with zero moment (status exceeds_limits beyond it; exit 1 if any point did not trim).",
    )
    plant_arg(t)
    t.add_argument("--envelope", choices=("cuboid", "ellipsoid"), default="cuboid", help="envelope shape (default cuboid)")
    t.add_argument("--limits", nargs=3, type=float, default=[8.0, 8.0, 3.0], metavar=("U", "V", "W"),
                   help="|u|, |v|, |w| limits or semi-axes [m/s] (default 8 8 3)")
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
        0 when every point trimmed, 1 when some did not: their balance did not
        converge, needs a negative thrust, or needs a thrust outside what the
        rotors give with zero moment (``exceeds_limits``); they are listed in
        the status column, and one line on stderr counts them by status.

    Notes
    -----
    Columns ``limit`` and ``limit_ratio``: the bound each point's required
    load factor is held against (``n_z_max``, or ``n_z_min`` below the
    rotors' least thrust) and required over available
    (:func:`alloc.aircraft.trim.trim`); empty and NaN for points whose
    balance failed.
    """
    from ..aircraft import (
        cuboid_boundary_points,
        ellipsoid_boundary_points,
        trim,
    )

    rows_format(args.out, "csv")  # a bad --out is refused before any work
    plant, aero = load_plant_arg(args)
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
        "n_z": r.n_z,
        "limit": r.limit,
        "limit_ratio": r.limit_ratio,
        "alpha_deg": np.degrees(r.alpha),
        "beta_deg": np.degrees(r.beta),
        "residual_N": r.residual,
        "status": r.status,
    }
    bad = int(np.count_nonzero(~r.trimmed))
    report, writer = rows_report(args.out, columns, "csv", extra={"plant": plant_record(plant, aero)},
                                 warnings=[f"alloc: {_summary(r)}"] if bad else (), status=1 if bad else 0)
    return emit(report, writer)


def _summary(r: TrimResult) -> str:
    """The one-line account of the points that did not trim, by status, for stderr (without the ``alloc: `` prefix).

    Parameters
    ----------
    r : TrimResult
        A trim with at least one point not ``converged``.

    Returns
    -------
    str
        E.g. ``8 of 8 points did not trim: 4 exceeds_limits (required n_z up
        to 24.95 times the rotors' n_z_max 2.396), 4 negative_thrust (see the
        status, limit and limit_ratio columns)``.
    """
    from ..aircraft.trim import TRIM_STATUSES

    parts = []
    for status in TRIM_STATUSES[1:]:
        count = int(np.count_nonzero(r.status == status))
        if not count:
            continue
        text = f"{count} {status}"
        if status == "exceeds_limits":
            lo, hi = r.n_z_range
            pieces = []
            for name, bound, worst in (("n_z_max", hi, np.max), ("n_z_min", lo, np.min)):
                sel = r.exceeds_limits & (r.limit == name)
                if np.any(sel):
                    word = "up to" if name == "n_z_max" else "down to"
                    pieces.append(f"required n_z {word} {worst(r.limit_ratio[sel]):.4g} times the rotors' {name} {bound:.4g}")
            text += f" ({'; '.join(pieces)})"
        parts.append(text)
    bad = int(np.count_nonzero(~r.trimmed))
    return f"{bad} of {r.status.size} points did not trim: {', '.join(parts)} (see the status, limit and limit_ratio columns)"
