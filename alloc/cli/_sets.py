"""The set a command's options name (``--set`` or ``--plant`` with ``--channels``), its channels, units and records."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import AllocError
from ._args import DEFAULT_CHANNELS, DEFAULT_PLANT
from ._plants import plant_record
from ._units import ROTOR_INPUT_UNIT, units_field

__all__ = [
    "NO_UNITS",
    "channel_names",
    "file_units",
    "input_record",
    "load_set_arg",
    "refuse_channels_with_set",
    "set_from_args",
    "set_path",
    "set_record",
    "set_units",
]

#: The ``units`` field of a report on a set file that states no units.
NO_UNITS = "the set file's own units (it states none)"


def load_set_arg(source: str | Path):
    """The set named by ``--set``: a built-in set name (``alloc sets``) or a set file (.json, .mat, .csv); with its path.

    Parameters
    ----------
    source : str or path-like
        A built-in name such as ``"rotor8"`` or a path.

    Returns
    -------
    ams : AttainableMomentSet
        With the file's channels and units when it gives them.
    path : Path
    """
    from ..runtime.files import load_set

    path = set_path(source)
    return load_set(path), path


def set_path(source: str | Path) -> Path:
    """The file of ``--set``: a built-in set's file, or the path as given (not checked here)."""
    from ..runtime.set_files import set_file_path

    return set_file_path(source)


def set_from_args(args: argparse.Namespace):
    """The set of ``--set``/``--plant`` (:func:`~alloc.cli._args.set_source_args`) and a one-line description of where it came from.

    Raises
    ------
    AllocError
        ``--channels`` given with ``--set``: a set file's rows are its own
        channels, and ``--channels`` selects the rows of a plant's AMS only.
    """
    if args.set is not None:
        ams, path = load_set_arg(args.set)
        refuse_channels_with_set(args, ams)
        return ams, f"set {path.name}"
    from ..aircraft import hover_ams, load_plant
    from ..aircraft.channels import check_channels

    plant = load_plant(args.plant or DEFAULT_PLANT)
    channels = check_channels(args.channels if args.channels is not None else DEFAULT_CHANNELS)
    return hover_ams(plant, None, channels), f"plant {plant.name} [{', '.join(channels)}; origin at hover]"


def channel_names(ams) -> tuple[str, ...]:
    """The names of the set's rows: its own channels, else ``v1 .. vk``."""
    return ams.channels if ams.channels is not None else tuple(f"v{i + 1}" for i in range(ams.k))


def file_units(ams) -> dict[str, str] | str:
    """A set file's own units (carried by the loaded set), else the note :data:`NO_UNITS`."""
    return ams.units if ams.units is not None else NO_UNITS


def set_record(source: str | Path, path: Path) -> dict[str, object]:
    """Which set file ran, for every output: the built-in name (or None), the file and the SHA-256 of its bytes."""
    import hashlib

    from ..runtime.data import builtin_sets

    try:
        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        digest = None
    return {"builtin": str(source) if str(source) in builtin_sets() else None, "file": str(path), "file_sha256": digest}


def input_record(args: argparse.Namespace) -> dict[str, object]:
    """The input of ``--set``/``--plant`` as recorded in a report: a set file or a plant."""
    if args.set is not None:
        return {"kind": "set file"} | set_record(args.set, set_path(args.set))
    from ..aircraft import load_plant

    channels = args.channels if args.channels is not None else DEFAULT_CHANNELS
    return {"kind": "plant", "channels": list(channels)} | plant_record(load_plant(args.plant or DEFAULT_PLANT))  # no aerodynamics


def refuse_channels_with_set(args: argparse.Namespace, ams) -> None:
    """Raise :class:`AllocError` when ``--channels`` came with ``--set`` (a set file's rows are its own channels)."""
    if getattr(args, "channels", None) is None:
        return
    has = f"its own channels ({', '.join(ams.channels)})" if ams.channels is not None else f"its own {ams.k} rows of B"
    raise AllocError(f"--channels applies to --plant only; the set {args.set!r} has {has}: drop --channels, "
                     "or use --plant NAME --channels ...")


def set_units(args: argparse.Namespace, ams) -> dict[str, str] | str:
    """The units of the set of ``--set``/``--plant``, for a report's ``units`` field.

    A plant's AMS: its channels in SI and u = ω² [rad²/s²].  A set file: its
    own ``units`` object (carried by ``ams``), else a note that it states none.
    """
    if args.set is not None:
        return file_units(ams)
    channels = args.channels if args.channels is not None else DEFAULT_CHANNELS
    return units_field(channels, u=ROTOR_INPUT_UNIT, note="B maps u to the channels; the set's origin and every moment absolute")
