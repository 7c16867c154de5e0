"""Interrupts while worker processes start and run: held back while they start, never seen by the workers.

A terminal sends SIGINT to the whole process group; the calling process owns
it, ends its workers itself and stops the map at once (see the contract in
:mod:`alloc.runtime.executor`).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

__all__: list[str] = []


class _HeldInterrupts:
    """Python-level SIGINT/SIGTERM handler that notes the signal while active, and passes it on once not.

    Installed by :func:`_interrupts_held` in place of the handlers in effect
    (``previous``); should a restore be skipped, it forwards to them.
    """

    def __init__(self, previous: dict[int, Any]) -> None:
        self.previous = previous
        self.active = True
        self.held: list[int] = []

    def __call__(self, signum: int, frame: object) -> None:
        if self.active:
            self.held.append(signum)
            return
        handler = self.previous.get(signum)
        if callable(handler):
            handler(signum, frame)


@contextlib.contextmanager
def _interrupts_held() -> Iterator[None]:
    """While worker processes are started: SIGINT blocked, and interrupts delivered only afterwards.

    Children inherit the signal mask of the thread that starts them, and so
    do threads, so workers started here (or by threads started here, such as
    Dask's event loop) begin with SIGINT blocked: a Ctrl-C while a worker
    imports its modules, before it can install its own handler, no longer
    makes it print a traceback.

    In the main thread the SIGINT and SIGTERM handlers (the command makes
    SIGTERM raise KeyboardInterrupt too) are also held back: a
    KeyboardInterrupt raised inside ``Process.start()``, after the worker
    exists but before the pool has noted it, would leave a worker nobody
    terminates, and the interpreter would wait for it at exit forever.  A
    signal that arrives meanwhile is raised again when the block ends; none
    is lost.  SIGTERM is held, not blocked: blocked, it would stay blocked in
    the workers, which the parent ends with SIGTERM.

    Without ``pthread_sigmask`` (Windows) this does nothing.
    """
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    from multiprocessing import resource_tracker

    holder: _HeldInterrupts | None = None
    if threading.current_thread() is threading.main_thread():
        previous = {signum: signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)}
        holder = _HeldInterrupts({signum: handler for signum, handler in previous.items() if callable(handler)})
        for signum in holder.previous:
            signal.signal(signum, holder)
    mask = None
    try:
        # multiprocessing's resource tracker, started with the first semaphore of this
        # process (a pool's queues), blocks SIGINT around its own start and then
        # *unblocks* it, undoing the mask set below: start it first (a no-op once
        # running).  With the handlers held, no KeyboardInterrupt can leave its lock
        # taken either (which would hang the pool's threads, and the exit, for good).
        resource_tracker.ensure_running()
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        yield
    finally:
        if holder is not None:
            holder.active = False  # from here on it passes signals on, restored or not
            for signum, handler in holder.previous.items():
                signal.signal(signum, handler)
        if mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        if holder is not None:
            for signum in dict.fromkeys(holder.held):
                signal.raise_signal(signum)


def _is_interrupt(exc: BaseException | None) -> bool:
    """True for KeyboardInterrupt, SystemExit and every other BaseException that is not an Exception."""
    return exc is not None and not isinstance(exc, Exception)
