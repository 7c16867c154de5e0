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
:func:`~alloc.runtime.dask_executor._run_pickled_chunk`), so every array arrives aligned and writeable.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from ..errors import ExecutorClosedError, InputError
from .dask_executor import DaskExecutor
from .executor_base import MAX_WORKERS_PER_CORE, Executor, R, SerialExecutor, T, _check_workers, max_workers
from .process_executor import ProcessExecutor

__all__ = [
    "EXECUTOR_KINDS",
    "MAX_WORKERS_PER_CORE",
    "DaskExecutor",
    "Executor",
    "ExecutorClosedError",
    "MapLike",
    "ProcessExecutor",
    "SerialExecutor",
    "make_executor",
    "max_workers",
    "run_map",
]

#: The executor kinds :func:`make_executor` knows.
EXECUTOR_KINDS: tuple[str, ...] = ("serial", "process", "dask")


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
