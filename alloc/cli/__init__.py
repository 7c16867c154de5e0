"""The ``alloc`` command: argument parsing and output files only; the science lives in the library.

One module per command, each with ``add_parser(sub)`` (its options, beside
its handler) and ``run(args) -> int``.  Bad input prints one line,
``alloc: error: ...``, and exits with status 2.
"""

from __future__ import annotations

import importlib
import signal
import threading
import sys
from collections.abc import Sequence

from ..errors import AllocError
from ._common import Parser

__all__ = ["main", "COMMANDS", "build_parser"]

#: The commands, in the order ``alloc --help`` lists them (module names under alloc.cli).
COMMANDS: tuple[str, ...] = (
    "verify", "scale", "allocate", "compare", "sets", "aero", "trim", "rms", "optimize", "failures", "uncertainty", "ams",
)


def build_parser() -> Parser:
    """The ``alloc`` argument parser with every command's sub-parser."""
    parser = Parser(
        prog="alloc",
        description="alloc: control allocation and controllability analysis of aircraft with redundant effectors "
        "(attainable and required moment sets, exact ray solvers, direct allocation, tilt optimization).",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"alloc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``alloc`` command; returns the exit status (0 ok, 1 disagreement found, 2 bad input).

    Parameters
    ----------
    argv : sequence of str, optional
        The command-line arguments after the program name, e.g.
        ``["verify", "--directions", "1000"]``; None reads ``sys.argv[1:]``.

    Returns
    -------
    int
        The command's status: 0 ok, 1 a disagreement or an untrimmed point
        found, 2 bad input or an unreadable/unwritable file (one line
        ``alloc: error: ...`` on stderr), 130 interrupted (Ctrl-C or SIGTERM; nothing is written).
    """
    args = build_parser().parse_args(argv)
    run = importlib.import_module(f"{__name__}.{args.command}").run
    previous = _terminate_as_interrupt()
    try:
        return run(args)
    except AllocError as exc:
        print(f"alloc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"alloc: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2
    except MemoryError:
        print("alloc: error: the run needs more memory than this machine can give (MemoryError); nothing was written: "
              "ask for fewer directions, samples, grid points or workers", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("alloc: interrupted; nothing was written", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _terminate_as_interrupt() -> object:
    """Handle SIGTERM like Ctrl-C (staged files removed, exit 130); returns the previous handler (None off the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
