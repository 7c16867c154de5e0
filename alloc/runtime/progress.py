"""Progress of the long stages of a run: a bar on a terminal, one plain line at start and end elsewhere.

A command wraps each long stage (the LP solves of a verification, the Monte
Carlo samples, the rows of a resolution study, the rotor-failure cases, an
optimizer's sweep) in a :class:`Stage` with its own description and unit, and
passes :meth:`Stage.update` wherever the library takes ``progress=``::

    from functools import partial
    from alloc.runtime.progress import Stage

    with Stage("Monte Carlo samples", 200, unit="sample", quiet=args.quiet) as stage:
        res = analyse_uncertainty(plant, req, n_samples=200, map=partial(ex.map, progress=stage.update))

What it shows depends on ``mode`` (default ``"auto"``):

* ``"bar"``: a tqdm bar on ``stream``, labelled ``desc`` and counting in
  ``unit`` (``Monte Carlo samples:  40%|████      | 80/200 [00:12<00:18, 6.6sample/s]``);
  it disappears when the stage ends.
* ``"lines"``: one line when the stage starts and one when it is done, with
  the count and the elapsed time::

      alloc: Monte Carlo samples: 200 samples, started
      alloc: Monte Carlo samples: done, 200 samples in 31.4 s

  (no line after a stage that raised: the command's error line follows).
* ``"off"``: nothing (``quiet=True`` always means off, as does a stage of
  ``total=0``).
* ``"auto"``: ``"bar"`` when ``stream`` is a terminal and the environment
  variable ``CI`` is unset, else ``"lines"`` (logs, pipes, CI, a redirected
  stderr).

The stream is standard error unless given; nothing is written to standard
output, so a command's table and files are the same with or without progress.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import IO, Any, Self

from .._helpers import format_duration
from ..errors import InputError

__all__ = ["PROGRESS_MODES", "Stage"]

#: The values of :class:`Stage`'s ``mode``.
PROGRESS_MODES: tuple[str, ...] = ("auto", "bar", "lines", "off")


class Stage:
    """Progress of one long stage: a labelled bar on a terminal, a start and a done line elsewhere.

    Use it as a context manager (the stage starts on entry and ends on a
    normal exit; an exception ends it silently), or call :meth:`start` and
    :meth:`close` yourself.  :meth:`update` is the ``progress`` callback of
    the library's sweeps and of :meth:`alloc.runtime.executor.Executor.map`.

    Parameters
    ----------
    desc : str
        What the stage does, shown before the bar or in each line
        (``"LP solves"``, ``"Monte Carlo samples"``, ``"failure cases"``).
    total : int or None
        Number of units the stage will do (``>= 0``); None when not known
        in advance (the bar then counts without a percentage).  A stage of
        ``total=0`` shows nothing.
    unit : str
        One unit, singular (``"LP"``, ``"sample"``, ``"row"``, ``"case"``).
    units : str, optional
        Its plural for the lines (default ``unit + "s"``).
    quiet : bool
        Show nothing (the commands' ``--quiet``).
    mode : {"auto", "bar", "lines", "off"}
        See the module docstring; default ``"auto"``.
    stream : text file, optional
        Where progress goes; default ``sys.stderr`` (looked up when the
        stage starts).
    clock : callable, optional
        Seconds as a float (default :func:`time.perf_counter`); for tests.

    Attributes
    ----------
    count : int
        Units done so far.
    mode : str
        The resolved mode once started: ``"bar"``, ``"lines"`` or ``"off"``.

    Raises
    ------
    InputError
        ``total`` negative or not an integer, ``unit``/``desc`` empty, or an
        unknown ``mode``.
    """

    def __init__(
        self,
        desc: str,
        total: int | None,
        *,
        unit: str,
        units: str | None = None,
        quiet: bool = False,
        mode: str = "auto",
        stream: IO[str] | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        if not isinstance(desc, str) or not desc.strip():
            raise InputError(f"desc must be a non-empty string; got {desc!r}")
        if not isinstance(unit, str) or not unit.strip():
            raise InputError(f"unit must be a non-empty string; got {unit!r}")
        if total is not None and (isinstance(total, bool) or not isinstance(total, int) or total < 0):
            raise InputError(f"total must be an integer >= 0 or None; got {total!r}")
        if mode not in PROGRESS_MODES:
            raise InputError(f"mode must be one of {', '.join(PROGRESS_MODES)}; got {mode!r}")
        self.desc = desc
        self.total = total
        self.unit = unit
        self.units = units if units is not None else (unit if unit.endswith("s") else unit + "s")
        self.quiet = bool(quiet)
        self._requested = mode
        self._stream = stream
        self._clock = clock if clock is not None else time.perf_counter
        self.count = 0
        self.mode = "off"
        self._bar: Any = None
        self._t0: float | None = None
        self._closed = False

    # ------------------------------------------------------------ lifecycle
    def _resolve(self, stream: IO[str]) -> str:
        if self.quiet or self.total == 0 or self._requested == "off":
            return "off"
        if self._requested != "auto":
            return self._requested
        try:
            tty = bool(stream.isatty())
        except (AttributeError, ValueError):  # no isatty, or a closed stream
            tty = False
        return "bar" if tty and not os.environ.get("CI") else "lines"

    def start(self) -> Self:
        """Begin the stage: open the bar, or write the start line; returns the stage."""
        if self._t0 is not None:
            return self
        stream = self._stream if self._stream is not None else sys.stderr
        self._stream = stream
        self.mode = self._resolve(stream)
        self._t0 = self._clock()
        if self.mode == "bar":
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, desc=self.desc, unit=self.unit, file=stream, leave=False, dynamic_ncols=True)
        elif self.mode == "lines":
            size = "" if self.total is None else f"{self.total:,} {self.unit if self.total == 1 else self.units}, "
            self._write(f"alloc: {self.desc}: {size}started")
        return self

    def update(self, n: int = 1) -> None:
        """Count ``n`` more units done (the ``progress`` callback of the sweeps).

        Parameters
        ----------
        n : int
            Units just finished, ``>= 0``.
        """
        if self._t0 is None:
            self.start()
        self.count += int(n)
        if self._bar is not None:
            self._bar.update(n)

    @property
    def elapsed(self) -> float:
        """Seconds since :meth:`start` (0 before)."""
        return 0.0 if self._t0 is None else self._clock() - self._t0

    def close(self, *, done: bool = True) -> None:
        """End the stage: close the bar; in ``"lines"`` mode write the done line (when ``done``); idempotent.

        Parameters
        ----------
        done : bool
            False when the stage stopped on an error: no done line.
        """
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self.mode == "lines" and done:
            self._write(f"alloc: {self.desc}: done, {self.count:,} {self.unit if self.count == 1 else self.units} "
                        f"in {format_duration(self.elapsed, 'clock')}")

    def _write(self, line: str) -> None:
        assert self._stream is not None
        self._stream.write(line + "\n")
        self._stream.flush()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close(done=exc_type is None)

    def __repr__(self) -> str:
        return f"<Stage {self.desc!r} {self.count}/{self.total} {self.unit} mode={self.mode}>"
