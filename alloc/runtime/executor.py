"""One interface for running a sweep: serially, on a local process pool, or on Dask.

Every sweep in alloc (resolution studies, rotor-failure cases, Monte Carlo
samples, optimizer populations) maps a function over a list of inputs through
an :class:`Executor` made by :func:`make_executor`:

>>> import math
>>> with make_executor("serial") as ex:
...     ex.map(math.sqrt, [1.0, 4.0, 9.0])
[1.0, 2.0, 3.0]

Contract
--------
* ``map(fn, items)`` returns ``[fn(x) for x in items]``: same order, same
  values bit for bit whatever the kind, provided ``fn`` is a deterministic
  function of its input.  Draw random numbers *before* mapping and pass them in
  the items; never draw them inside ``fn``.
* For ``"process"`` and ``"dask"``, ``fn`` and the items travel to other
  processes, so they must be picklable.  For ``"process"`` (which uses the
  ``spawn`` start method on every platform) ``fn`` must be a module-level
  function of an importable module, a builtin, or a :func:`functools.partial`
  of one, not a lambda or a function defined inside another function; Dask
  (cloudpickle) also accepts lambdas.  Scripts that start a pool or a
  ``LocalCluster`` need the usual ``if __name__ == "__main__":`` guard.
* Items are sent in contiguous chunks of ``ceil(len(items) / (4 * workers))``
  (at most four chunks per worker), so thousands of tiny tasks cost a few
  messages, while uneven costs still balance.
* An exception raised by ``fn`` reaches the caller as the same exception type
  (the remote traceback is attached as ``__cause__`` by the process pool, and
  in the traceback by Dask); the chunks not yet started are cancelled and the
  executor stays usable.
* An interrupt (``KeyboardInterrupt``, ``SystemExit`` or any other
  ``BaseException`` that is not an ``Exception``) that leaves ``map`` or the
  ``with`` block stops the work at once instead of waiting for the running
  chunks: the process pool's workers are terminated (the next ``map`` starts
  a new pool), and a local Dask cluster's workers are killed and the executor
  closed.  Workers never see Ctrl-C themselves (the calling process owns it),
  so a terminal's SIGINT to the whole process group prints no worker
  traceback.  A normal ``close()`` still waits for the running chunks.

Bit-for-bit identity and BLAS threads
-------------------------------------
Multithreaded BLAS splits long reductions between threads, so ``x @ x`` for a
long vector or an SVD can change in the last bit with the number of BLAS
threads.  Workers therefore run with the same BLAS thread settings as the
calling process: process-pool workers inherit its environment, and the local
Dask cluster started here does *not* apply Dask's default
``OMP_NUM_THREADS=1`` / ``MKL_NUM_THREADS=1`` / ``OPENBLAS_NUM_THREADS=1``
(which would also leak into this process's ``os.environ``).  To run workers
single-threaded, set ``OMP_NUM_THREADS=1`` (or the BLAS-specific variable)
before starting Python: the serial reference then uses it too.  Workers of a
remote Dask cluster reproduce the serial run only if they have the same
library builds, CPU kind and thread settings.

The price: ``workers`` processes each running a multithreaded BLAS
oversubscribe the cores, which makes large-matrix tasks (hundreds of rows)
*slower* than the serial loop; setting ``OMP_NUM_THREADS=1`` fixes that too.
alloc's usual tasks (3 x m matrices, small LPs) are below the sizes where
BLAS starts threads.

Dask's own serialization can also hand large arrays over at unaligned
addresses, where numpy skips BLAS and rounds differently; chunks and their
results therefore travel to and from Dask workers as plain pickles (see
:func:`_run_pickled_chunk`), so every array arrives aligned and writeable.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
import multiprocessing.connection
import operator
import os
import pickle
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from types import TracebackType
from typing import Any, Protocol, Self, TypeVar, runtime_checkable

from ..errors import (
    DependencyUnavailableError,
    ExecutorClosedError,
    InputError,
    WorkerLostError,
)

__all__ = [
    "EXECUTOR_KINDS",
    "DaskExecutor",
    "Executor",
    "ExecutorClosedError",
    "MapLike",
    "ProcessExecutor",
    "SerialExecutor",
    "make_executor",
    "run_map",
]

T = TypeVar("T")
R = TypeVar("R")

#: The executor kinds :func:`make_executor` knows.
EXECUTOR_KINDS: tuple[str, ...] = ("serial", "process", "dask")

# Variables Dask's nanny sets to 1 in every worker by default
# (``distributed.nanny.pre-spawn-environ``); see the module docstring.
_BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")

_DASK_MISSING = "executor 'dask' needs dask.distributed: pip install 'alloc[dist]'"


@runtime_checkable
class Executor(Protocol):
    """What every executor offers: an ordered ``map`` and ``close``.

    Attributes
    ----------
    kind : str
        One of :data:`EXECUTOR_KINDS`.
    workers : int
        Number of tasks that can run at once (``>= 1``).
    """

    kind: str

    @property
    def workers(self) -> int: ...

    def map(
        self,
        fn: Callable[[T], R],
        items: Sequence[T],
        *,
        progress: Callable[[int], None] | None = None,
    ) -> list[R]:
        """``[fn(x) for x in items]``, in order; ``progress(n)`` as ``n`` more items finish."""
        ...

    def close(self) -> None:
        """Release the workers; idempotent."""
        ...

    def __enter__(self) -> Self: ...

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...


class _Chunk:
    """A contiguous run of items and the function to apply to each; runs in a worker.

    A picklable callable (module-level class), so one message carries many items.
    """

    def __init__(self, fn: Callable[[Any], Any], items: list[Any]) -> None:
        self.fn = fn
        self.items = items

    def __call__(self) -> list[Any]:
        fn = self.fn
        return [fn(item) for item in self.items]


# Pickle protocol of the chunks sent to and from Dask workers (see _run_pickled_chunk).
_WIRE_PROTOCOL = 4


def _run_pickled_chunk(blob: bytes) -> bytes:
    """Unpickle a chunk, run it and return its results pickled (runs on a Dask worker).

    Dask's own serialization ships large numpy buffers out of band and can hand
    them over at unaligned addresses (``a.flags.aligned`` False); numpy then
    skips BLAS and rounds differently, so ``a @ a.T`` changes in the last bit.
    Plain pickle with protocol 4 copies every array into a fresh, aligned,
    writeable allocation, exactly as the process pool does, in both directions.

    Parameters
    ----------
    blob : bytes
        A :class:`_Chunk` pickled with cloudpickle.

    Returns
    -------
    bytes
        The chunk's list of results, pickled with cloudpickle.
    """
    import cloudpickle

    chunk = pickle.loads(blob)
    return cloudpickle.dumps(chunk(), protocol=_WIRE_PROTOCOL)


def _chunk_bounds(n_items: int, workers: int) -> list[tuple[int, int]]:
    """Contiguous ``[start, stop)`` slices of ``ceil(n / (4 workers))`` items each.

    Parameters
    ----------
    n_items : int
        Number of items, ``>= 1``.
    workers : int
        Number of workers, ``>= 1``.

    Returns
    -------
    list of (int, int)
        At most ``4 * workers`` slices covering ``range(n_items)`` in order.
    """
    size = max(1, -(-n_items // (4 * workers)))
    return [(start, min(start + size, n_items)) for start in range(0, n_items, size)]


def _default_workers() -> int:
    """Number of CPUs this process may use."""
    return os.cpu_count() or 1


#: Local workers per core at most: more processes than this only compete for the cores and for memory.
MAX_WORKERS_PER_CORE = 4


def max_workers() -> int:
    """The most local workers alloc starts: :data:`MAX_WORKERS_PER_CORE` per core of this machine."""
    return MAX_WORKERS_PER_CORE * _default_workers()


def _check_workers(workers: int | None) -> int | None:
    """``workers`` as an int from 1 to :func:`max_workers` (or None, the default: one per core), else :class:`InputError`."""
    if workers is None:
        return None
    expected = "workers must be an integer >= 1 (or None for one per core)"
    if isinstance(workers, bool):
        raise InputError(f"{expected}; got {workers!r}")
    try:
        value = operator.index(workers)
    except TypeError:
        raise InputError(f"{expected}; got {type(workers).__name__} {workers!r}") from None
    if value < 1:
        raise InputError(f"{expected}; got {value}")
    if value > max_workers():
        raise InputError(
            f"workers must be at most {max_workers()} ({MAX_WORKERS_PER_CORE} per core, {_default_workers()} cores here); got {value}: "
            "more processes only compete for the cores and the memory"
        )
    return value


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


def _lost_worker(kind: str, exc: BaseException) -> WorkerLostError:
    return WorkerLostError(
        f"a worker of the {kind} executor was lost ({type(exc).__name__}: {exc or 'no detail'}); "
        "nothing of this map was kept: run again (with fewer --workers if memory ran short)"
    )


def _check_map_args(fn: object, progress: object) -> None:
    if not callable(fn):
        raise InputError(f"fn must be callable; got {type(fn).__name__}")
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be callable or None; got {type(progress).__name__}")


def _serial_map(
    fn: Callable[[T], R], items: Sequence[T], progress: Callable[[int], None] | None
) -> list[R]:
    out = []
    for item in items:
        out.append(fn(item))
        if progress is not None:
            progress(1)
    return out


class _ExecutorBase:
    """Context-manager plumbing and the closed flag shared by all executors."""

    kind: str = ""

    def __init__(self) -> None:
        self._closed = False

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has been called."""
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise ExecutorClosedError(
                f"executor {self.kind!r} is closed; make a new one with make_executor()"
            )

    def close(self) -> None:
        """Release the workers; idempotent."""
        self._closed = True

    def _abort(self) -> None:
        """Close at once after an interrupt: what is running is abandoned, not waited for; idempotent."""
        self.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """:meth:`close`, or after an interrupt (a BaseException that is not an Exception) an immediate stop."""
        if _is_interrupt(exc):
            self._abort()
        else:
            self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"<{type(self).__name__} workers={self.workers} {state}>"

    @property
    def workers(self) -> int:  # pragma: no cover - overridden
        raise NotImplementedError


class SerialExecutor(_ExecutorBase):
    """A plain loop in this process (``kind="serial"``, ``workers=1``)."""

    kind = "serial"

    @property
    def workers(self) -> int:
        """Always 1."""
        return 1

    def map(
        self,
        fn: Callable[[T], R],
        items: Sequence[T],
        *,
        progress: Callable[[int], None] | None = None,
    ) -> list[R]:
        """``[fn(x) for x in items]``, calling ``progress(1)`` after each item.

        Parameters
        ----------
        fn : callable
            Function of one item.
        items : sequence, length n
            Inputs.
        progress : callable, optional
            Called with the number of items just finished.

        Returns
        -------
        list, length n
        """
        _check_map_args(fn, progress)
        self._check_open()
        return _serial_map(fn, list(items), progress)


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


def _restore_environ(saved: dict[str, str]) -> None:
    """Make ``os.environ`` equal to ``saved`` again."""
    for name in set(os.environ) - set(saved):
        del os.environ[name]
    for name, value in saved.items():
        if os.environ.get(name) != value:
            os.environ[name] = value


def _import_distributed() -> tuple[Any, Any, Any]:
    """The modules ``(dask, distributed, cloudpickle)``, else :class:`DependencyUnavailableError`."""
    try:
        import cloudpickle
        import dask
        import distributed
    except ImportError as exc:
        raise DependencyUnavailableError(_DASK_MISSING) from exc
    return dask, distributed, cloudpickle


#: How long a Dask client waits for a scheduler before giving up [s].
SCHEDULER_TIMEOUT_S = 10.0


def _is_lost_dask_work(exc: BaseException) -> bool:
    """A Dask failure that means lost work (a killed worker, a forgotten or cancelled future), not an error of ``fn``."""
    import concurrent.futures

    names = {"KilledWorker", "FutureCancelledError", "CancelledError", "CommClosedError"}
    return isinstance(exc, concurrent.futures.CancelledError) or type(exc).__name__ in names


#: How long each step of closing a Dask cluster after an interrupt may take [s].
ABORT_TIMEOUT_S = 2.0


class _BelowCritical(logging.Filter):
    """Drops every record below CRITICAL."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.CRITICAL


@contextlib.contextmanager
def _cluster_logs_muted() -> Iterator[None]:
    """Drop what a cluster being torn down logs in this process (below CRITICAL), until the block ends.

    Killing workers under a running scheduler makes its coroutines log
    closed connections ("Batched Comm Closed") after the cluster has put its
    handlers' levels back, and leaves failed futures nobody awaits, which
    asyncio reports as "Future exception was never retrieved" when they are
    collected.  A filter on distributed's own handlers (it gives ``tornado``
    and ``bokeh`` the same one) and on the ``asyncio`` logger drops those
    records; :func:`gc.collect` at the end of the block collects such futures
    while the filter is in place.
    """
    import gc

    drop = _BelowCritical()
    targets: list[logging.Filterer] = [logging.getLogger("asyncio")]
    for name in ("distributed", "tornado", "bokeh"):
        targets += logging.getLogger(name).handlers
    for target in targets:
        target.addFilter(drop)
    try:
        yield
        gc.collect()
    finally:
        for target in targets:
            target.removeFilter(drop)


def _retrieve_exception(future: Any) -> None:
    """Done-callback that reads a future's exception, so that an unread one is never logged."""
    if not future.cancelled():
        future.exception()


async def _kill_nanny_workers(cluster: Any) -> None:
    """On the cluster's event loop: keep every nanny from restarting its worker, and SIGKILL the worker processes.

    A worker that is being started (a nanny restarting one that died, e.g.
    by a SIGTERM to the process group) is killed as soon as it has started:
    the kill request is queued behind the start.
    """
    for nanny in list(getattr(cluster, "workers", {}).values()):
        close_gracefully = getattr(nanny, "close_gracefully", None)
        if callable(close_gracefully):
            close_gracefully()  # "do not restart the worker if it goes away"
        # Nanny.process is its WorkerProcess, whose .process is the AsyncProcess.
        process = getattr(getattr(nanny, "process", None), "process", None)
        if process is not None:
            with contextlib.suppress(ValueError):  # the process was closed meanwhile
                process.kill().add_done_callback(_retrieve_exception)


def _kill_local_workers(cluster: Any) -> None:
    """Kill the worker processes of a LocalCluster at once (their running tasks are abandoned)."""
    cluster.sync(_kill_nanny_workers, cluster, callback_timeout=ABORT_TIMEOUT_S)


def _end_local_cluster_now(cluster: Any, *, workers_killed: bool = False) -> None:
    """Close a LocalCluster after an interrupt: kill its workers (unless ``workers_killed``), then close it.

    Errors are dropped (the interrupt is what the caller sees), and so is
    what the closing cluster logs below CRITICAL; the worker processes are
    daemons of this process and end with it in any case.
    """
    with _cluster_logs_muted():
        with contextlib.suppress(Exception):
            if not workers_killed:
                _kill_local_workers(cluster)
        with contextlib.suppress(Exception):
            cluster.close(timeout=ABORT_TIMEOUT_S)


class DaskExecutor(_ExecutorBase):
    """Tasks on a Dask distributed cluster (``kind="dask"``).

    Without ``scheduler`` a :class:`distributed.LocalCluster` of ``workers``
    single-threaded worker processes is started and shut down by :meth:`close`.
    It is quiet: no dashboard, and distributed's logs are silenced below
    CRITICAL (a task's failure reaches the caller as its exception instead of
    a logged "Compute Failed").  Its workers leave Ctrl-C to this process; an
    interrupt kills them and closes the executor at once.  With ``scheduler``
    the executor connects to a running cluster and :meth:`close` only
    disconnects (an interrupt cancels this executor's tasks and disconnects).

    Parameters
    ----------
    workers : int, optional
        Local cluster: number of worker processes, default ``os.cpu_count()``.
        Remote cluster: the parallelism used for chunking, default the number
        of worker threads the scheduler reports at each :meth:`map`.
    scheduler : str, optional
        Address of a running scheduler, e.g. ``"tcp://127.0.0.1:8786"``.

    Raises
    ------
    DependencyUnavailableError
        dask.distributed is not installed.
    InputError
        The scheduler cannot be reached.
    """

    kind = "dask"

    def __init__(self, *, workers: int | None = None, scheduler: str | None = None) -> None:
        super().__init__()
        workers = _check_workers(workers)
        if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
            raise InputError(
                f"scheduler must be an address string such as 'tcp://host:8786'; got {scheduler!r}"
            )
        dask, distributed, self._cloudpickle = _import_distributed()
        self._as_completed = distributed.as_completed
        self._cluster: Any = None
        if scheduler is None:
            self._workers: int | None = workers if workers is not None else _default_workers()
            environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}))
            for name in _BLAS_THREAD_VARS:
                environ.pop(name, None)
            saved_environ = dict(os.environ)
            try:
                try:
                    # With SIGINT blocked here, the cluster's event-loop thread and so every
                    # worker process it starts (restarts too) begin with it blocked: Ctrl-C
                    # is this process's.  An interrupt while the cluster starts takes effect
                    # once it is up (a second or two), and the cluster is then closed at once.
                    with _interrupts_held(), dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
                        self._cluster = distributed.LocalCluster(
                            n_workers=self._workers,
                            threads_per_worker=1,
                            processes=True,
                            dashboard_address=None,
                            # The scheduler serves /health and /metrics even without a
                            # dashboard, on port 8787 unless told otherwise: take a free port.
                            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
                            silence_logs=logging.CRITICAL,
                        )
                finally:
                    # The nanny writes its worker environment (PYTHONHASHSEED, ...) into
                    # this process's os.environ; undo that so later subprocesses are unaffected.
                    _restore_environ(saved_environ)
                self._client = distributed.Client(self._cluster, set_as_default=False)
            except BaseException as exc:
                if self._cluster is not None:
                    if _is_interrupt(exc):
                        _end_local_cluster_now(self._cluster)
                    else:
                        self._cluster.close()
                raise
        else:
            self._workers = workers
            try:
                self._client = distributed.Client(scheduler, set_as_default=False, timeout=SCHEDULER_TIMEOUT_S)
            except (OSError, ValueError, TypeError) as exc:  # OSError includes TimeoutError; ValueError: a malformed address
                raise InputError(
                    f"scheduler: cannot connect to the dask scheduler at {scheduler!r} within {SCHEDULER_TIMEOUT_S:g} s: "
                    f"{type(exc).__name__}: {exc}"
                ) from None
        self._address: str = self._client.scheduler.address

    @property
    def client(self) -> Any:
        """The :class:`distributed.Client` in use."""
        return self._client

    @property
    def scheduler_address(self) -> str:
        """Address of the scheduler, e.g. ``"tcp://127.0.0.1:40123"``."""
        return self._address

    @property
    def workers(self) -> int:
        """Number of tasks that can run at once (see the ``workers`` parameter)."""
        if self._workers is not None:
            return self._workers
        if self._closed:
            return 1
        return max(1, sum(self._client.nthreads().values()))

    def map(
        self,
        fn: Callable[[T], R],
        items: Sequence[T],
        *,
        progress: Callable[[int], None] | None = None,
    ) -> list[R]:
        """``[fn(x) for x in items]`` computed on the cluster, in order.

        Parameters
        ----------
        fn : callable
            Function of one item; pickled with cloudpickle.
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
        WorkerLostError
            The cluster lost a worker or the chunk's data (a killed worker; scattered inputs cannot be recomputed).
        Exception
            Whatever ``fn`` raised on a worker, as the same type.
        KeyboardInterrupt
            Interrupted (Ctrl-C, or any BaseException that is not an
            Exception): the chunks are cancelled; a local cluster's workers
            are killed at once and the executor is closed (make a new one to
            go on), a remote cluster is left running.
        """
        _check_map_args(fn, progress)
        self._check_open()
        items = list(items)
        if not items:
            return []
        client = self._client
        bounds = _chunk_bounds(len(items), self.workers)
        dumps = self._cloudpickle.dumps
        blobs = [
            dumps(_Chunk(fn, items[start:stop]), protocol=_WIRE_PROTOCOL) for start, stop in bounds
        ]
        # Scatter the inputs rather than embedding them in the task graph: no
        # "Sending large graph" warning for big arrays, and tasks run where their data is.
        data = client.scatter(blobs, hash=False)
        del blobs
        futures = client.map(_run_pickled_chunk, data, pure=False)
        try:
            if progress is not None:
                sizes = {fut.key: stop - start for fut, (start, stop) in zip(futures, bounds)}
                for fut in self._as_completed(futures, loop=client.loop):
                    if fut.status != "finished":
                        fut.result()  # raises the worker's exception (or CancelledError)
                    progress(sizes[fut.key])
            results = client.gather(futures)
        except BaseException as exc:
            if _is_interrupt(exc) and self._cluster is not None:
                # A running task cannot be stopped short of its worker: kill the local
                # workers (and close) rather than wait for the chunks they are computing.
                self._abort()
                raise
            client.cancel(futures + data)
            if _is_lost_dask_work(exc):
                raise _lost_worker("dask", exc) from None
            raise
        finally:
            del futures, data  # release the cluster's copies
        return [value for blob in results for value in pickle.loads(blob)]

    def close(self) -> None:
        """Disconnect, and shut the local cluster down if this executor started it; idempotent."""
        if self._closed:
            return
        super().close()
        try:
            self._client.close()
        finally:
            if self._cluster is not None:
                self._cluster.close()

    def _abort(self) -> None:
        """Close at once after an interrupt: kill the local workers instead of waiting for their tasks; idempotent.

        Errors on the way are dropped: the interrupt that led here is what the caller sees.
        """
        if self._closed:
            return
        super().close()
        with _cluster_logs_muted():
            with contextlib.suppress(Exception):
                if self._cluster is not None:
                    _kill_local_workers(self._cluster)
            with contextlib.suppress(Exception):
                self._client.close(timeout=ABORT_TIMEOUT_S)
            if self._cluster is not None:
                _end_local_cluster_now(self._cluster, workers_killed=True)


def make_executor(
    kind: str = "process",
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    single_threaded_blas: bool = False,
) -> Executor:
    """Make the executor every alloc sweep runs through.

    Parameters
    ----------
    kind : {"serial", "process", "dask"}
        ``"serial"``: a plain loop.  ``"process"`` (default): a local process
        pool.  ``"dask"``: a Dask distributed cluster, local or remote.
    workers : int, optional
        Number of parallel workers, ``>= 1``; default ``os.cpu_count()``.
        ``"serial"`` accepts only None or 1.
    scheduler : str, optional
        ``"dask"`` only: address of a running scheduler
        (``"tcp://127.0.0.1:8786"``); without it a local cluster is started.
    single_threaded_blas : bool
        ``"process"`` only: start the workers with one BLAS thread each.  Many
        small numpy tasks then run about ``workers`` times faster than serially
        instead of slower (measured on alloc's Monte Carlo: 1.7x with 2
        workers, against 0.7x with the default threads).  Results stay
        bit-identical for work without long BLAS reductions (every alloc sweep
        is tested); a long reduction (``x @ x`` of a 50,000-vector, an SVD) can
        change in its last bit.

    Returns
    -------
    Executor
        Use it as a context manager, or call ``close()`` when done.

    Raises
    ------
    InputError
        Unknown ``kind``, ``workers < 1``, or ``scheduler`` given for a kind
        other than ``"dask"``.
    DependencyUnavailableError
        ``kind="dask"`` and dask.distributed is not installed.
    """
    if not isinstance(kind, str) or kind not in EXECUTOR_KINDS:
        known = ", ".join(repr(k) for k in EXECUTOR_KINDS)
        raise InputError(f"unknown executor kind {kind!r}; expected one of {known}")
    checked = _check_workers(workers)
    if scheduler is not None and kind != "dask":
        raise InputError(f"scheduler is used only by kind 'dask'; got kind {kind!r}")
    if kind == "serial":
        if checked not in (None, 1):
            raise InputError(
                "executor 'serial' runs one task at a time; "
                f"workers must be None or 1; got {checked}"
            )
        return SerialExecutor()
    if kind == "process":
        return ProcessExecutor(workers=checked, single_threaded_blas=single_threaded_blas)
    return DaskExecutor(workers=checked, scheduler=scheduler)


#: A map-like callable, as scipy's ``workers``: ``map(func, items)`` returns ``[func(x) for x in items]`` in order.
MapLike = Callable[[Callable[[Any], Any], Sequence[Any]], Sequence[Any]]


def run_map(fn: Callable[[T], R], items: Sequence[T], map: MapLike | None, progress: Callable[[int], None] | None = None) -> list[R]:
    """``map(fn, items)`` as a list; with ``map=None``, serially in this process with ``progress(1)`` per item.

    Library sweeps call this, so the kind of executor is the caller's choice
    (a command passes ``functools.partial(executor.map, progress=...)``).
    """
    if map is None:
        return SerialExecutor().map(fn, items, progress=progress)
    return list(map(fn, items))
