"""``alloc aero``: aerodynamic coefficient tables of a plant."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import AllocError
from ._args import Parser, plant_arg
from ._emit import Report, emit

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc aero`` and its options to the command's sub-parsers."""
    aero = sub.add_parser("aero", help="aerodynamic tables of a plant", description="Aerodynamic coefficient tables.")
    aero_sub = aero.add_subparsers(dest="aero_command", required=True, parser_class=Parser)
    build = aero_sub.add_parser(
        "build",
        help="build the full-envelope coefficient table of a plant from its component model",
        description="Evaluate the component build-up model on the (alpha, beta) grid and write <plant>.csv and <plant>.json.",
    )
    plant_arg(build, tilt_help=None)  # the aerodynamic tables do not depend on the rotors
    build.add_argument("--step-deg", type=float, metavar="DEG", help="grid step in alpha and beta (default 2.5)")
    build.add_argument("--out", type=Path, default=Path("aero-out"), metavar="DIR",
                       help="output folder (default aero-out; the committed tables are regenerated with --out data/aero "
                       "from the repository root); a table of another geometry already there is never overwritten")
    return aero


def run(args: argparse.Namespace) -> int:
    """Run ``alloc aero`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc aero build`` (as :func:`add_parser` declares them).

    Returns
    -------
    int
        0 on success; bad input raises :class:`~alloc.errors.AllocError`, which
        :func:`alloc.cli.main` turns into status 2.
    """
    from ..aircraft import load_plant
    from ..aircraft.aero import BuildUpModel
    from ..aircraft.tables import DEFAULT_STEP_DEG, build_table, plant_fingerprint, write_table

    plant = load_plant(args.plant)
    step = DEFAULT_STEP_DEG if args.step_deg is None else args.step_deg
    command = (f"alloc aero build --plant {args.plant}" + ("" if args.step_deg is None else f" --step-deg {args.step_deg:g}")
               + f" --out {args.out.as_posix()}")
    table = build_table(plant, step_deg=step)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AllocError(f"output folder {str(args.out)!r} cannot be created: {exc.strerror or exc}") from None
    csv_path, json_path = args.out / f"{plant.name}.csv", args.out / f"{plant.name}.json"
    _refuse_another_geometry(json_path, plant_fingerprint(plant, step_deg=step))
    # the table's two files are the library's format (the user cache writes them too): write_table stages and renames them
    write_table(table, csv_path, json_path, model_parameters=BuildUpModel(plant).parameters, command=command)
    return emit(Report(lines=[f"wrote {csv_path} ({table.values.shape[0]} x {table.values.shape[1]} grid, step {step:g} deg) "
                              f"and {json_path}"]), None)


def _refuse_another_geometry(json_path: Path, fingerprint: str) -> None:
    """A table already at ``json_path`` is replaced only by the table of the same geometry (its ``geometry_sha256``).

    A copy of a plant with other aerodynamics but the same name must not overwrite the original's table (the
    committed ``data/aero/evtol8.csv`` included); an unreadable or older JSON without the field is refused too.
    """
    import json

    if not json_path.exists():
        return
    try:
        recorded = json.loads(json_path.read_text(encoding="utf-8")).get("geometry_sha256")
    except (OSError, ValueError, AttributeError):
        recorded = None
    if recorded != fingerprint:
        raise AllocError(f"{str(json_path)!r} holds the table of another geometry (geometry_sha256 {str(recorded)[:12]}…, this "
                         f"plant's {fingerprint[:12]}…); nothing was written: choose another --out, or remove that table first")
