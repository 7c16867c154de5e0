"""The ``alloc`` command: argument parsing and output files only; the science lives in the library.

One module per command, each with ``add_parser(sub)`` (its options, beside
its handler) and ``run(args) -> int``, which parses, calls the library,
describes its output set and console text as a :class:`~alloc.cli._emit.Report`
and returns :func:`~alloc.cli._emit.emit` of it; a command is registered by
its name in :data:`COMMANDS`.  Bad input prints one line,
``alloc: error: ...``, and exits with status 2.
"""

from __future__ import annotations

import _thread
import importlib
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from ..errors import AllocError
from ._args import Parser

__all__ = ["COMMANDS", "build_parser", "main"]

#: The commands, in the order ``alloc --help`` lists them (module names under alloc.cli).
COMMANDS: tuple[str, ...] = (
    "verify", "scale", "allocate", "compare", "simulate", "sets", "aero", "trim", "rms", "optimize", "failures", "uncertainty", "ams",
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
    _usable_output_streams()
    previous = _terminate_as_interrupt()
    lost = _LostInterrupts() if threading.current_thread() is threading.main_thread() else None
    try:
        # Parsing imports every command's module (half a second): an interrupt then is one line too.
        parser = build_parser()
        words = list(sys.argv[1:] if argv is None else argv)
        if not words:  # bare `alloc`: what it can do, as --help shows it
            parser.print_help()
            return 0
        args = parser.parse_args(words)
        run = importlib.import_module(f"{__name__}.{args.command}").run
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
        if lost is not None:
            lost.close()
        _forget_interrupt_in_exec()
        print("alloc: interrupted; nothing was written", file=sys.stderr)
        return 130
    finally:
        if lost is not None:
            lost.close()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _usable_output_streams() -> None:
    """Printing never fails the run: a closed stdout or stderr (``alloc scale >&-``) goes to the null device, and
    a stream whose encoding lacks a character (``PYTHONIOENCODING=ascii`` and the µ of a timing) writes it as a
    backslash escape instead of raising after the files were written."""
    import os

    for name in ("stdout", "stderr"):
        stream = getattr(sys, name)
        if stream is None:
            setattr(sys, name, open(os.devnull, "w", encoding="utf-8"))  # noqa: SIM115 - lives as long as the process
        elif getattr(stream, "errors", None) == "strict" and hasattr(stream, "reconfigure"):
            try:
                stream.reconfigure(errors="backslashreplace")
            except (ValueError, OSError, AttributeError):
                pass


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


#: How long after Python ignored an interrupt it is delivered again [s].
REDELIVER_S = 0.05


class _LostInterrupts:
    """Delivers again a KeyboardInterrupt that Python had to ignore, for the duration of a command.

    A signal's handler raises KeyboardInterrupt wherever the main thread
    is; inside a ``__del__`` method or a weakref callback (importlib runs one
    for every module lock it drops, often during the first samples' lazy
    imports) Python cannot raise it, prints ``Exception ignored in ...`` and
    goes on: the interrupt would be lost and the run would keep going.  While
    installed, this :data:`sys.unraisablehook` takes such a KeyboardInterrupt
    silently and interrupts the main thread again :data:`REDELIVER_S` later,
    in ordinary code; every other unraisable exception goes to the previous
    hook.  :meth:`close` puts that hook back.
    """

    def __init__(self) -> None:
        self._previous = sys.unraisablehook
        self._open = True
        self._lock = threading.Lock()
        sys.unraisablehook = self._hook

    def _hook(self, unraisable: Any) -> None:
        exc_type = getattr(unraisable, "exc_type", None)
        if self._open and isinstance(exc_type, type) and issubclass(exc_type, KeyboardInterrupt):
            timer = threading.Timer(REDELIVER_S, self._redeliver)
            timer.daemon = True
            timer.start()
            return
        self._previous(unraisable)

    def _redeliver(self) -> None:
        with self._lock:
            if self._open:
                _thread.interrupt_main()  # the SIGINT handler, in the main thread: KeyboardInterrupt

    def close(self) -> None:
        """Stop delivering interrupts again and restore the previous hook; idempotent."""
        with self._lock:
            if not self._open:
                return
            self._open = False
        if sys.unraisablehook == self._hook:
            sys.unraisablehook = self._previous


def _forget_interrupt_in_exec() -> None:
    """Keep the exit status 130 of a handled interrupt that had passed through code run by ``exec``.

    CPython notes a KeyboardInterrupt that leaves code run by ``exec`` of a
    string (how dataclasses and namedtuple define their methods, so an
    interrupt during an import can take that way) and, even though the
    command caught it, ends the process by SIGINT instead of with the status
    ``main`` returns.  Each ``exec`` of a string clears that note first.
    """
    exec("")  # noqa: S102 - an empty string, for its side effect described above


def _terminate_as_interrupt() -> object:
    """Handle SIGTERM like Ctrl-C (staged files removed, exit 130); returns the previous handler (None off the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
