"""What every executor shares: the protocol, the closed flag and ``with`` block, chunks, the check of ``workers``.

The executors themselves are :class:`SerialExecutor` (here),
:class:`~alloc.runtime.process_executor.ProcessExecutor` and
:class:`~alloc.runtime.dask_executor.DaskExecutor`; the contract they keep is
in :mod:`alloc.runtime.executor`, whose :func:`~alloc.runtime.executor.make_executor`
builds them.
"""

from __future__ import annotations

import operator
import os
from collections.abc import Callable, Sequence
from types import TracebackType
from typing import Any, Protocol, Self, TypeVar, runtime_checkable

from ..errors import ExecutorClosedError, InputError, WorkerLostError
from .interrupts import _is_interrupt

__all__ = ["MAX_WORKERS_PER_CORE", "Executor", "SerialExecutor", "max_workers"]

T = TypeVar("T")
R = TypeVar("R")

# Variables Dask's nanny sets to 1 in every worker by default
# (``distributed.nanny.pre-spawn-environ``); see the module docstring.
_BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


@runtime_checkable
class Executor(Protocol):
    """What every executor offers: an ordered ``map`` and ``close``.

    Attributes
    ----------
    kind : str
        One of :data:`~alloc.runtime.executor.EXECUTOR_KINDS`.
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
