"""The Dask distributed cluster behind ``make_executor("dask")``: a quiet local cluster or a running one, chunks as plain pickles.

dask and distributed are imported when a :class:`DaskExecutor` is made, never
on import of this module.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from ..errors import DependencyUnavailableError, InputError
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
)
from .interrupts import _interrupts_held, _is_interrupt

__all__ = ["ABORT_TIMEOUT_S", "SCHEDULER_TIMEOUT_S", "DaskExecutor"]

_DASK_MISSING = "executor 'dask' needs dask.distributed: pip install 'alloc[dist]'"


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
