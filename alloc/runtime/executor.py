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
import logging
import multiprocessing
import operator
import os
import pickle
import time
from collections.abc import Callable, Sequence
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
    """Pool-worker initializer: a daemon thread ends this worker when its parent dies (even by SIGKILL)."""
    import threading

    def watch() -> None:
        while True:
            time.sleep(PARENT_CHECK_SECONDS)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="alloc-parent-watch", daemon=True).start()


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

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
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
                pool = cf.ProcessPoolExecutor(max_workers=self._workers, mp_context=multiprocessing.get_context("spawn"),
                                              initializer=_exit_with_parent, initargs=(os.getpid(),))
                if self._single_threaded_blas:
                    list(pool.map(int, range(self._workers)))  # start every worker while the variables are set
            finally:
                for name, value in saved.items():
                    if value is None:
                        os.environ.pop(name, None)
                    else:
                        os.environ[name] = value
            self._pool = pool
        return self._pool

    def _discard_pool(self, *, wait: bool) -> None:
        pool, self._pool = self._pool, None
        if pool is not None:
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
        pool = self._get_pool()
        bounds = _chunk_bounds(len(items), self._workers)
        futures: dict[cf.Future[list[Any]], int] = {}
        try:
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


class DaskExecutor(_ExecutorBase):
    """Tasks on a Dask distributed cluster (``kind="dask"``).

    Without ``scheduler`` a :class:`distributed.LocalCluster` of ``workers``
    single-threaded worker processes is started and shut down by :meth:`close`.
    It is quiet: no dashboard, and distributed's logs are silenced below
    CRITICAL (a task's failure reaches the caller as its exception instead of
    a logged "Compute Failed").  With ``scheduler`` the executor connects to
    a running cluster and :meth:`close` only disconnects.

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
                with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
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
            try:
                self._client = distributed.Client(self._cluster, set_as_default=False)
            except BaseException:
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
