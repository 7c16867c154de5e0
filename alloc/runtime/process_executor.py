"""The local process pool behind ``make_executor("process")``: spawned workers, chunked tasks, interrupts that end them at once."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..errors import InputError
from .executor_base import (
    _BLAS_THREAD_VARS,
    R,
    T,
    _check_map_args,
    _check_workers,
    _Chunk,
    _chunk_bounds,
    _default_workers,
    _ExecutorBase,
    _lost_worker,
    _serial_map,
)
from .interrupts import _interrupts_held, _is_interrupt

__all__ = ["PARENT_CHECK_SECONDS", "TERMINATE_WAIT_S", "ProcessExecutor"]


#: How often a pool worker checks that the process that started it is still alive [s].
PARENT_CHECK_SECONDS = 1.0


def _exit_with_parent(parent: int) -> None:
    """Start a daemon thread that ends this worker when its parent dies (even by SIGKILL)."""

    def watch() -> None:
        while True:
            time.sleep(PARENT_CHECK_SECONDS)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="alloc-parent-watch", daemon=True).start()


def _ignore_interrupt(signum: int, frame: object) -> None:
    """SIGINT handler of a pool worker: nothing (the parent owns Ctrl-C and ends its workers)."""


def _init_pool_worker(parent: int) -> None:
    """Pool-worker initializer: Ctrl-C is the parent's, and the worker ends with its parent.

    A terminal sends SIGINT to the whole process group; a worker that raised
    KeyboardInterrupt would print its traceback while the parent, which
    handles the interrupt, terminates it anyway.  The worker starts with
    SIGINT blocked (see :func:`_interrupts_held`); here it gets a handler that
    does nothing, then SIGINT is unblocked.  A handler rather than
    ``SIG_IGN``: an ignored signal stays ignored in programs the task starts,
    a handled one is back to its default there.  SIGTERM keeps its default
    action (the worker ends without a word), which is how the parent
    terminates its workers.

    Parameters
    ----------
    parent : int
        Process id of the process that started the pool.
    """
    signal.signal(signal.SIGINT, _ignore_interrupt)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    _exit_with_parent(parent)


#: How long the workers of a terminated pool may take to end before they are killed [s].
TERMINATE_WAIT_S = 1.0


def _terminate_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Shut ``pool`` down without waiting for its running chunks: cancel the queued ones, terminate every worker.

    Returns once the workers have ended (SIGTERM; SIGKILL for any still
    alive after :data:`TERMINATE_WAIT_S`) and the pool's manager thread,
    finding them dead, has failed the running futures and exited: the
    interpreter's exit handler of concurrent.futures, which joins that
    thread, then has nothing to wait for.

    Parameters
    ----------
    pool : concurrent.futures.ProcessPoolExecutor
        The pool to end; unusable afterwards.
    """
    # ProcessPoolExecutor has no public way to reach its worker processes before
    # Python 3.14: ``_processes`` (pid -> multiprocessing.Process) is the dict that
    # 3.14's terminate_workers() itself reads.  Copied before shutdown(), which drops it.
    processes = list(dict(getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)  # also dropped by shutdown()
    terminate_workers = getattr(pool, "terminate_workers", None)
    if terminate_workers is not None:  # Python >= 3.14
        terminate_workers()
    else:
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            with contextlib.suppress(ValueError, OSError):  # closed, or ended meanwhile
                proc.terminate()
    sentinels = {}
    for proc in processes:
        with contextlib.suppress(ValueError):  # a closed Process has no sentinel
            sentinels[proc.sentinel] = proc
    # Wait on the sentinels, not join(): the manager thread reaps the workers itself.
    pending = set(sentinels)
    deadline = time.monotonic() + TERMINATE_WAIT_S
    while pending and (left := deadline - time.monotonic()) > 0:
        pending -= set(multiprocessing.connection.wait(list(pending), timeout=left))
    for sentinel in pending:
        with contextlib.suppress(ValueError, OSError):
            sentinels[sentinel].kill()
    # The manager thread now finds the workers dead, fails the running futures and
    # exits.  Wait for it: concurrent.futures' exit handler wakes it up without its
    # lock (Python 3.11) and fails with "Bad file descriptor" if it is closing meanwhile.
    if manager is not None:
        manager.join(TERMINATE_WAIT_S)


class ProcessExecutor(_ExecutorBase):
    """A local pool of ``workers`` processes (``kind="process"``), started on first use.

    Uses :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn``
    start method, reused across :meth:`map` calls until :meth:`close`.  With
    one worker, or at most one item, :meth:`map` runs in this process instead
    (same results, no start-up cost).

    Parameters
    ----------
    workers : int, optional
        Number of processes; default ``os.cpu_count()``.
    single_threaded_blas : bool
        If True, the workers start with ``OMP_NUM_THREADS``,
        ``MKL_NUM_THREADS`` and ``OPENBLAS_NUM_THREADS`` set to 1 (one BLAS
        thread each, so the processes do not compete for the cores); this
        process's environment is restored afterwards.
    """

    kind = "process"

    def __init__(self, *, workers: int | None = None, single_threaded_blas: bool = False) -> None:
        super().__init__()
        checked = _check_workers(workers)
        self._workers = checked if checked is not None else _default_workers()
        self._single_threaded_blas = bool(single_threaded_blas)
        self._pool: cf.ProcessPoolExecutor | None = None

    @property
    def workers(self) -> int:
        """Number of worker processes."""
        return self._workers

    def _get_pool(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            saved = {name: os.environ.get(name) for name in _BLAS_THREAD_VARS}
            try:
                if self._single_threaded_blas:
                    # Spawned workers read these when they load numpy: one BLAS thread each,
                    # so `workers` processes do not fight over the cores.
                    os.environ.update({name: "1" for name in _BLAS_THREAD_VARS})
                with _interrupts_held():  # the pool starts its workers in submit()
                    self._pool = pool = cf.ProcessPoolExecutor(
                        max_workers=self._workers, mp_context=multiprocessing.get_context("spawn"),
                        initializer=_init_pool_worker, initargs=(os.getpid(),))
                    # start every worker while the variables are set
                    started = [pool.submit(int, 0) for _ in range(self._workers)] if self._single_threaded_blas else []
                for fut in started:  # Ctrl-C is not blocked while the workers start up
                    fut.result()
            finally:
                for name, value in saved.items():
                    if value is None:
                        os.environ.pop(name, None)
                    else:
                        os.environ[name] = value
        return self._pool

    def _discard_pool(self, *, wait: bool, terminate: bool = False) -> None:
        """Drop the pool: shut it down (waiting for its running chunks if ``wait``), or with ``terminate`` end its workers now."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if terminate:
            _terminate_pool(pool)
        else:
            pool.shutdown(wait=wait, cancel_futures=True)

    def map(
        self,
        fn: Callable[[T], R],
        items: Sequence[T],
        *,
        progress: Callable[[int], None] | None = None,
    ) -> list[R]:
        """``[fn(x) for x in items]`` computed by the pool, in order.

        Parameters
        ----------
        fn : callable
            Picklable function of one item (module-level, builtin, or a
            :func:`functools.partial` of one).
        items : sequence, length n
            Picklable inputs.
        progress : callable, optional
            Called in this process with the number of items just finished,
            once per chunk as chunks complete.

        Returns
        -------
        list, length n

        Raises
        ------
        InputError
            ``fn`` cannot be pickled.
        WorkerLostError
            A worker process died (the pool is replaced for the next map).
        Exception
            Whatever ``fn`` raised in a worker, as the same type.
        KeyboardInterrupt
            Interrupted (Ctrl-C, or any BaseException that is not an
            Exception): the workers are terminated at once, not waited for,
            and the next map starts a new pool.
        """
        _check_map_args(fn, progress)
        self._check_open()
        items = list(items)
        if self._workers == 1 or len(items) <= 1:
            return _serial_map(fn, items, progress)
        try:
            pickle.dumps(fn)
        except Exception as exc:  # PicklingError, AttributeError, TypeError
            raise InputError(
                "fn must be picklable for executor 'process' (a module-level function, "
                f"not a lambda or a local function); pickling {fn!r} failed: {exc}"
            ) from exc
        bounds = _chunk_bounds(len(items), self._workers)
        futures: dict[cf.Future[list[Any]], int] = {}
        try:
            pool = self._get_pool()
            with _interrupts_held():  # submit() may start workers
                for k, (start, stop) in enumerate(bounds):
                    futures[pool.submit(_Chunk(fn, items[start:stop]))] = k
            chunks: list[list[Any]] = [[] for _ in bounds]
            for fut in cf.as_completed(futures):
                k = futures[fut]
                chunks[k] = fut.result()
                if progress is not None:
                    progress(len(chunks[k]))
        except BaseException as exc:
            for fut in futures:
                fut.cancel()
            if _is_interrupt(exc):
                # Ctrl-C, SIGTERM (as the command maps it), SystemExit: end the workers now
                # rather than wait for their chunks; the next map starts a fresh pool.
                self._discard_pool(wait=False, terminate=True)
                raise
            if isinstance(exc, BrokenProcessPool):
                # A worker died (e.g. killed); start a fresh pool on the next map.
                self._discard_pool(wait=False)
                raise _lost_worker("process", exc) from None
            raise
        return [value for chunk in chunks for value in chunk]

    def close(self) -> None:
        """Shut the pool down (waiting for running chunks); idempotent."""
        self._discard_pool(wait=True)
        super().close()

    def _abort(self) -> None:
        """Terminate the pool's workers without waiting for their chunks, and close; idempotent."""
        self._discard_pool(wait=False, terminate=True)
        super().close()
