"""The ``alloc`` commands' argument parsing: the parser, argument types, shared argument groups and ``--option`` values."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from ..errors import AllocError

__all__ = [
    "DEFAULT_CHANNELS",
    "DEFAULT_PLANT",
    "Parser",
    "above_one",
    "executor_args",
    "finite_float",
    "option_arg",
    "options_record",
    "output_args",
    "parse_options",
    "plant_arg",
    "positive_int",
    "requirements_arg",
    "seed_int",
    "set_source_args",
]

#: The plant of a command run without ``--plant``.
DEFAULT_PLANT = "evtol8"
#: The channels of a plant's AMS without ``--channels`` (the optimization paper's 3-channel sub-model).
DEFAULT_CHANNELS = ("n_z", "p_dot", "r_dot")


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"alloc: error: {message} (see '{self.prog} --help')\n")


# ----------------------------------------------------------------- argument types
def _integer_from(text: str, minimum: int, expected: str) -> int:
    """``text`` as an integer >= ``minimum``, else an ``argparse`` error saying ``expected`` and what was found."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}; got {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected {expected}; got {value}")
    return value


def positive_int(text: str) -> int:
    """``argparse`` type: an integer >= 1, else a one-line error (argparse names the argument) saying what was found."""
    return _integer_from(text, 1, "an integer >= 1")


def seed_int(text: str) -> int:
    """``argparse`` type of ``--seed``: a non-negative integer (numpy's generators reject negative seeds)."""
    return _integer_from(text, 0, "a non-negative integer")


def finite_float(text: str) -> float:
    """``argparse`` type: a finite number (``nan`` and ``inf`` parse as floats but are no angle or limit)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number; got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number; got {text!r}")
    return value


def above_one(text: str) -> float:
    """``argparse`` type of a condition-number limit: a finite number > 1."""
    value = finite_float(text)
    if not value > 1:
        raise argparse.ArgumentTypeError(f"expected a number > 1; got {text!r}")
    return value


# ----------------------------------------------------------------- argument groups
def plant_arg(p: argparse.ArgumentParser, *, tilt_help: str | None = "the rotor tilts analysed") -> None:
    """``--plant`` and, unless ``tilt_help`` is None, ``--tilt-deg`` (one angle with the file's sign pattern, or one
    signed angle per rotor)."""
    p.add_argument("--plant", default=DEFAULT_PLANT, metavar="NAME", help=f"plant file or built-in plant (default {DEFAULT_PLANT})")
    if tilt_help is None:
        return
    p.add_argument("--no-cache", action="store_true",
                   help="neither read nor write the user cache of aerodynamic tables built for a plant's own geometry "
                   "(the same as ALLOC_NO_CACHE=1); the table is built in memory")
    p.add_argument("--tilt-deg", type=finite_float, nargs="+", metavar="DEG",
                   help=f"{tilt_help}: one angle PHI (rotor i gets sign_i * PHI, sign_i the sign of the file's tilt, a zero "
                   "tilt counting as +1) or one signed angle per rotor in rotor order, as alloc optimize reports a design "
                   "(default: the file's tilts)")


def requirements_arg(p: argparse.ArgumentParser, default: str = "the paper's, four channels") -> None:
    """``--requirements FILE`` (a requirements TOML); ``default`` says what runs without it."""
    p.add_argument("--requirements", type=Path, metavar="FILE", help=f"requirements TOML (default: {default})")


def executor_args(p: argparse.ArgumentParser, *, default: str, what: str, note: str = "") -> None:
    """``--executor`` (serial, process, dask) and ``--scheduler``; ``what`` names what runs there, ``note`` why the default."""
    from ..runtime.executor import EXECUTOR_KINDS

    p.add_argument("--executor", choices=EXECUTOR_KINDS, default=default, help=f"where {what} run (default {default}{note})")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address (with --executor dask; default: a local cluster)")


def output_args(p: argparse.ArgumentParser, folder: str, *, figures: str = "the PNG figure",
                quiet: str = "no progress (a bar on a terminal, one line per stage otherwise) and no table") -> None:
    """``--out DIR`` (default ``folder``), ``--no-figures`` and ``--quiet``: the options :func:`~alloc.cli._emit.emit` honours."""
    p.add_argument("--out", type=Path, default=Path(folder), metavar="DIR",
                   help=f"output folder (default {folder}; made only when the run succeeds)")
    p.add_argument("--no-figures", action="store_true", help=f"skip {figures} (and remove an earlier run's copy from --out)")
    p.add_argument("--quiet", action="store_true", help=quiet)


def set_source_args(p: argparse.ArgumentParser) -> None:
    """``--set NAME_OR_FILE`` or ``--plant NAME`` (its rotors' hover AMS) with ``--channels`` (plants only)."""
    src = p.add_mutually_exclusive_group()
    src.add_argument("--set", metavar="FILE",
                     help="set file (.json {B, u_min, u_max, origin}, .mat with QCAT's B, umin, umax, or .csv), "
                     "or a built-in set name (alloc sets); "
                     "the set's own channels are used (--channels is refused)")
    src.add_argument(
        "--plant",
        metavar="NAME",
        help=f"plant file or built-in plant (default {DEFAULT_PLANT!r}): its rotors' AMS at the file's tilt, origin at hover",
    )
    p.add_argument(
        "--channels",
        nargs="+",
        metavar="C",
        help="channels of the plant's AMS (default: n_z p_dot r_dot; any of n_z p_dot q_dot r_dot); with --plant only",
    )


# ----------------------------------------------------------------- --option KEY=VALUE
def option_arg(p: argparse.ArgumentParser, *, scope: str = "") -> None:
    """``--option KEY=VALUE`` (repeatable), an option of the method; ``scope`` adds what the option applies to."""
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="an option of the method, e.g. gamma=1e6 or weights=[1,2,1,2] (JSON values, else the text; "
                   f"repeatable){scope}")


def parse_options(items: list[str]) -> dict[str, object]:
    """``["gamma=1e6", "weights=[1,2]"]`` as ``{"gamma": 1e6, "weights": [1, 2]}``: JSON values, else the text itself.

    Parameters
    ----------
    items : list of str
        ``KEY=VALUE`` texts from ``--option``.

    Returns
    -------
    dict
        Option names (stripped) to values; a key given twice is an error.
    """
    out: dict[str, object] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise AllocError(f"--option {item!r} must be KEY=VALUE, e.g. gamma=1e6")
        if key.strip() in out:
            raise AllocError(f"--option {key.strip()!r} is given twice")
        try:
            value: object = json.loads(text)
        except ValueError:
            value = text
        out[key.strip()] = value
    return out


def options_record(options: object) -> dict[str, object] | None:
    """An allocator's options instance (a dataclass) as a JSON-ready mapping of its fields; None stays None."""
    import dataclasses

    if options is None:
        return None
    return {f.name: getattr(options, f.name) for f in dataclasses.fields(options)}
