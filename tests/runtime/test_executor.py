"""The executor contract: every kind returns the serial results, in order, bit for bit.

The tasks are numpy/stdlib functions (or ``functools.partial`` of them), so
spawned workers can unpickle them without importing this test module.
"""

from __future__ import annotations

import functools
import math
import multiprocessing
import operator
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from alloc.errors import AllocError, DependencyUnavailableError, InputError, SolverUnavailableError, WorkerLostError
from alloc.runtime.executor import EXECUTOR_KINDS, Executor, ExecutorClosedError, make_executor
from alloc.runtime.executor_base import _chunk_bounds

SPECTRAL_NORM = functools.partial(np.linalg.norm, ord=2)  # an SVD per item
SQUARE = functools.partial(np.linalg.matrix_power, n=2)  # a BLAS matmul on the item itself
IS_ALIGNED = operator.attrgetter("flags.aligned")


@pytest.fixture(scope="module")
def dask_executor():
    """One LocalCluster of 2 single-threaded workers for the whole module."""
    pytest.importorskip("distributed")
    with make_executor("dask", workers=2) as ex:
        yield ex


@pytest.fixture(scope="module")
def process_executor():
    with make_executor("process", workers=2) as ex:
        yield ex


@pytest.fixture(params=["serial", "process", "dask"])
def executor(request):
    """Each kind in turn; the pools are shared across tests."""
    if request.param == "serial":
        return make_executor("serial")
    return request.getfixturevalue(f"{request.param}_executor")


def _matrices(sizes, seed):
    rng = np.random.default_rng(seed)
    return [rng.standard_normal((int(n), int(n))) for n in sizes]


# ---------------------------------------------------------------------------
# Same values, same order


def test_every_listed_kind_is_offered_and_nothing_else():
    """The command line offers exactly the kinds the library builds, and an unknown kind's error lists them all."""
    from alloc.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._subparsers._group_actions if a.dest == "command")
    for name in ("rms", "failures", "uncertainty", "optimize"):
        option = next(a for a in sub.choices[name]._actions if "--executor" in a.option_strings)
        assert tuple(option.choices) == EXECUTOR_KINDS, name
    with pytest.raises(InputError, match=r"expected one of " + ", ".join(f"'{k}'" for k in EXECUTOR_KINDS) + "$"):
        make_executor("threads")


def test_every_kind_is_an_executor(executor):
    assert isinstance(executor, Executor)
    assert executor.kind in EXECUTOR_KINDS
    assert executor.workers == (1 if executor.kind == "serial" else 2)


def test_1000_items_bit_identical_to_serial(executor):
    """1,000 spectral norms of random 5x5 matrices: exact equality with the plain loop."""
    items = _matrices([5] * 1000, seed=1)
    expected = [SPECTRAL_NORM(a) for a in items]
    out = executor.map(SPECTRAL_NORM, items)
    assert len(out) == 1000
    assert all(type(v) is np.float64 for v in out)
    assert out == expected


def test_1000_stdlib_items_identical(executor):
    items = list(np.random.default_rng(2).uniform(0.0, 1e6, 1000))
    assert executor.map(math.sqrt, items) == [math.sqrt(x) for x in items]


def test_large_arrays_bit_identical_and_aligned(executor):
    """Named hard case 'shipped-arrays-alignment'.

    Dask's own serialization can deliver large arrays at unaligned addresses,
    where numpy skips BLAS and ``a @ a`` rounds differently.  Results computed
    on shipped arrays, and computations on the returned arrays, must match the
    serial run bit for bit, and the returned arrays must be ordinary ones.
    """
    rng = np.random.default_rng(3)
    items = _matrices(rng.integers(120, 260, 16), seed=4)
    expected = [SQUARE(a) for a in items]
    out = executor.map(SQUARE, items)
    assert all(r.flags.aligned and r.flags.writeable for r in out)
    for k, (r, e) in enumerate(zip(out, expected)):
        assert np.array_equal(r, e), f"item {k} differs"
        assert np.array_equal(r @ r.T, e @ e.T), f"item {k}: result behaves differently"


def test_shipped_arrays_are_aligned(executor):
    """Named hard case 'shipped-arrays-alignment', probed directly.

    Workers see the items, and the caller sees the results, as aligned,
    writeable arrays (Dask's out-of-band frames can land at odd addresses).
    """
    rng = np.random.default_rng(8)
    items = [rng.standard_normal(int(n)) for n in rng.integers(15_000, 40_000, 32)]
    for _ in range(3):
        assert all(executor.map(IS_ALIGNED, items))
        out = executor.map(np.copy, items)
        assert all(r.flags.aligned and r.flags.writeable for r in out)
        assert all(np.array_equal(r, x) for r, x in zip(out, items))


def test_blas_threaded_reductions_identical(executor):
    """Named hard case 'blas-threaded-reduction'.

    OpenBLAS splits ``x @ x`` between threads for long vectors, so the last
    bit depends on the thread count; workers must run with the caller's
    settings (Dask's default OPENBLAS_NUM_THREADS=1 would break this).
    """
    rng = np.random.default_rng(5)
    items = [rng.standard_normal(50_000) for _ in range(8)]
    expected = [np.linalg.norm(x) for x in items]
    assert executor.map(np.linalg.norm, items) == expected


def test_order_kept_when_costs_vary(executor):
    """Big and tiny matrices interleaved: later chunks finish first, results stay in order."""
    sizes = [220, 3, 180, 2, 150, 4, 120, 5, 90, 6, 60, 7, 30, 8, 250, 1]
    items = _matrices(sizes, seed=6)
    out = executor.map(np.linalg.eigvalsh, items)
    assert [len(v) for v in out] == sizes
    for k, (r, a) in enumerate(zip(out, items)):
        assert np.array_equal(r, np.linalg.eigvalsh(a)), f"item {k}"


def test_progress_counts_sum_to_len(executor):
    calls = []
    items = list(range(1, 101))
    out = executor.map(math.sqrt, [float(x) for x in items], progress=calls.append)
    assert out == [math.sqrt(x) for x in items]
    assert sum(calls) == 100
    assert all(isinstance(n, int) and n >= 1 for n in calls)
    if executor.kind == "serial":
        assert calls == [1] * 100
    else:
        # ceil(100 / (4 * 2)) = 13 items per chunk -> 8 chunks
        assert sorted(calls) == [9] + [13] * 7


def test_empty_items(executor):
    calls = []
    assert executor.map(math.sqrt, [], progress=calls.append) == []
    assert calls == []


def test_single_item(executor):
    assert executor.map(math.sqrt, [16.0]) == [4.0]


def test_exception_propagates_and_executor_survives(executor):
    items = [4.0, 9.0, -1.0, 16.0, 25.0, 36.0]
    with pytest.raises(ValueError, match="math domain error") as info:
        executor.map(math.sqrt, items)
    assert type(info.value) is ValueError
    with pytest.raises(ValueError, match="math domain error"):
        executor.map(math.sqrt, items, progress=lambda n: None)
    assert executor.map(math.sqrt, [4.0, 9.0, 16.0]) == [2.0, 3.0, 4.0]


def test_progress_exception_propagates(executor):
    def boom(n):
        raise KeyError("stop")

    with pytest.raises(KeyError, match="stop"):
        executor.map(math.sqrt, [1.0, 4.0, 9.0], progress=boom)
    assert executor.map(math.sqrt, [1.0, 4.0]) == [1.0, 2.0]


@pytest.mark.parametrize("n_items", [1, 2, 7, 8, 9, 100, 1000, 1001])
@pytest.mark.parametrize("workers", [1, 2, 3, 16])
def test_chunks_cover_items_in_order(n_items, workers):
    bounds = _chunk_bounds(n_items, workers)
    assert bounds[0][0] == 0 and bounds[-1][1] == n_items
    assert all(a[1] == b[0] for a, b in zip(bounds, bounds[1:]))
    assert all(stop > start for start, stop in bounds)
    assert len(bounds) <= 4 * workers
    assert len({stop - start for start, stop in bounds[:-1]}) <= 1


# ---------------------------------------------------------------------------
# Arguments


def test_unknown_kind_lists_known_ones():
    with pytest.raises(InputError, match="'serial', 'process', 'dask'") as info:
        make_executor("gpu")
    assert "gpu" in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_bad_workers(workers):
    with pytest.raises(InputError, match="workers must be an integer >= 1"):
        make_executor("process", workers=workers)


def test_numpy_integer_workers_accepted():
    with make_executor("process", workers=np.int64(2)) as ex:
        assert ex.workers == 2 and type(ex.workers) is int


def test_serial_takes_no_workers():
    assert make_executor("serial", workers=1).workers == 1
    with pytest.raises(InputError, match="workers must be None or 1"):
        make_executor("serial", workers=4)


def test_scheduler_only_for_dask():
    with pytest.raises(InputError, match="scheduler is used only by kind 'dask'"):
        make_executor("process", scheduler="tcp://127.0.0.1:8786")


def test_fn_must_be_callable(executor):
    with pytest.raises(InputError, match="fn must be callable"):
        executor.map(3.0, [1.0])


def test_process_rejects_unpicklable_fn_and_survives(process_executor):
    with pytest.raises(InputError, match="picklable"):
        process_executor.map(lambda x: x, [1, 2, 3])
    assert process_executor.map(abs, [-1, -2, 3]) == [1, 2, 3]


def test_missing_dask_says_pip_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    monkeypatch.setitem(sys.modules, "dask", None)
    with pytest.raises(DependencyUnavailableError, match=r"pip install 'alloc\[dist\]'") as info:
        make_executor("dask", workers=2)
    assert isinstance(info.value, ImportError)
    assert not isinstance(info.value, SolverUnavailableError)  # Dask is not a solver


def test_import_does_no_work():
    """``import alloc.runtime.executor`` imports neither dask nor distributed."""
    code = "import sys, alloc.runtime.executor; print(sorted({'dask', 'distributed'} & set(sys.modules)))"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------------------
# Life cycle


def test_serial_closes():
    with make_executor("serial") as ex:
        assert ex.map(abs, [-1]) == [1]
    assert ex.closed
    with pytest.raises(ExecutorClosedError, match="closed"):
        ex.map(abs, [-1])


def test_process_context_manager_shuts_pool_down():
    before = {p.pid for p in multiprocessing.active_children()}
    with make_executor("process", workers=2) as ex:
        assert ex.map(math.sqrt, [1.0, 4.0, 9.0, 16.0]) == [1.0, 2.0, 3.0, 4.0]
        first = {p.pid for p in multiprocessing.active_children()} - before
        assert ex.map(math.sqrt, [25.0, 36.0, 49.0]) == [5.0, 6.0, 7.0]
        assert {p.pid for p in multiprocessing.active_children()} - before == first  # pool reused
        assert 1 <= len(first) <= 2
    assert ex.closed
    assert not first & {p.pid for p in multiprocessing.active_children()}
    with pytest.raises(ExecutorClosedError) as info:
        ex.map(abs, [-1, -2])
    assert isinstance(info.value, RuntimeError) and isinstance(info.value, AllocError)
    ex.close()  # idempotent


def test_process_recovers_from_a_dead_worker():
    with make_executor("process", workers=2) as ex:
        with pytest.raises(WorkerLostError):  # one clear error, not the pool's BrokenProcessPool
            ex.map(os._exit, [3, 3])
        assert ex.map(math.sqrt, [4.0, 9.0]) == [2.0, 3.0]


def test_dask_external_scheduler(dask_executor):
    """Connecting by address: same results; close() disconnects but leaves the cluster running."""
    address = dask_executor.scheduler_address
    assert address.startswith("tcp://")
    items = _matrices([6] * 50, seed=7)
    with make_executor("dask", scheduler=address) as remote:
        assert remote.workers == 2  # from the scheduler's worker threads
        assert remote.map(SPECTRAL_NORM, items) == [SPECTRAL_NORM(a) for a in items]
    assert remote.client.status == "closed"
    assert dask_executor.map(math.sqrt, [4.0]) == [2.0]


def test_dask_unreachable_scheduler(monkeypatch):
    dask = pytest.importorskip("dask")
    pytest.importorskip("distributed")
    import alloc.runtime.dask_executor as dask_module

    monkeypatch.setattr(dask_module, "SCHEDULER_TIMEOUT_S", 0.5)  # the message, not the 10 s wait
    with dask.config.set({"distributed.comm.timeouts.connect": "0.5s"}):
        with pytest.raises(InputError, match="cannot connect to the dask scheduler"):
            make_executor("dask", scheduler="tcp://127.0.0.1:9")


def test_dask_accepts_lambdas(dask_executor):
    assert dask_executor.map(lambda x: 2 * x, [1, 2, 3]) == [2, 4, 6]


def test_dask_context_manager_closes_local_cluster():
    pytest.importorskip("distributed")
    from distributed.core import Status

    environ = dict(os.environ)
    before = {p.pid for p in multiprocessing.active_children()}
    with make_executor("dask", workers=1) as ex:
        assert dict(os.environ) == environ  # the nanny's PYTHONHASHSEED etc. did not leak
        assert ex.workers == 1
        assert ex.map(math.sqrt, [1.0, 4.0]) == [1.0, 2.0]
        cluster = ex.client.cluster
        started = {p.pid for p in multiprocessing.active_children()} - before
    assert ex.closed
    assert ex.client.status == "closed"
    assert cluster.status == Status.closed
    assert not started & {p.pid for p in multiprocessing.active_children()}
    with pytest.raises(ExecutorClosedError):
        ex.map(math.sqrt, [1.0])
    ex.close()  # idempotent


# ---------------------------------------------------------------------------
# Interrupts (the command-line side, with real signals, is tests/runtime/test_interrupts.py)

#: One chunk per item with two workers: an instant one, then chunks that would run for half a minute.
SLEEPS = [0.0, 30.0, 30.0, 30.0]


def _interrupt_on_first_progress(seen):
    """A progress callback that raises KeyboardInterrupt (as Ctrl-C would) once the first chunk is done."""

    def progress(n):
        seen.append(time.monotonic())
        raise KeyboardInterrupt

    return progress


def test_process_interrupt_terminates_the_running_workers_and_the_next_map_starts_afresh():
    with make_executor("process", workers=2) as ex:
        seen, workers = [], []

        def progress(n):
            workers.extend(ex._pool._processes.values())
            _interrupt_on_first_progress(seen)(n)

        with pytest.raises(KeyboardInterrupt):
            ex.map(time.sleep, SLEEPS, progress=progress)
        took = time.monotonic() - seen[0]
        # the running chunks sleep 30 s: returning within 10 s (room for a loaded CI machine) proves it did not wait
        assert took < 10.0, f"map returned {took:.1f} s after the interrupt: it waited for running chunks"
        assert len(workers) == 2 and not any(p.is_alive() for p in workers)
        assert ex._pool is None and not ex.closed  # usable: a new pool on the next map
        assert ex.map(math.sqrt, [4.0, 9.0]) == [2.0, 3.0]
        assert not {p.pid for p in workers} & set(ex._pool._processes)


def test_process_with_block_left_by_an_interrupt_terminates_the_pool():
    with pytest.raises(KeyboardInterrupt):
        with make_executor("process", workers=2) as ex:
            assert ex.map(abs, [-1, -2, -3, -4]) == [1, 2, 3, 4]
            workers = list(ex._pool._processes.values())
            raise KeyboardInterrupt
    assert ex.closed and ex._pool is None
    assert not any(p.is_alive() for p in workers)


@pytest.mark.skipif(not hasattr(signal, "pthread_sigmask"), reason="POSIX signals")
def test_process_workers_do_not_take_ctrl_c():
    """A terminal's SIGINT reaches every process of the group: the workers leave it to their parent."""
    with make_executor("process", workers=2) as ex:
        assert ex.map(abs, [-1, -2, -3, -4]) == [1, 2, 3, 4]
        pids = sorted(ex._pool._processes)
        for pid in pids:
            os.kill(pid, signal.SIGINT)
        time.sleep(0.3)
        assert ex.map(abs, [-5, -6, -7, -8]) == [5, 6, 7, 8]
        assert sorted(ex._pool._processes) == pids  # the same workers, none lost


def test_dask_interrupt_kills_the_local_workers_and_closes():
    pytest.importorskip("distributed")
    from distributed.core import Status

    ex = make_executor("dask", workers=2)
    cluster = ex.client.cluster
    seen = []
    with pytest.raises(KeyboardInterrupt):
        ex.map(time.sleep, SLEEPS, progress=_interrupt_on_first_progress(seen))
    took = time.monotonic() - seen[0]
    # the running tasks sleep 30 s: returning within 10 s (room for a loaded CI machine) proves it did not wait
    assert took < 10.0, f"map returned {took:.1f} s after the interrupt: it waited for running tasks"
    assert ex.closed and ex.client.status == "closed" and cluster.status == Status.closed
    with pytest.raises(ExecutorClosedError):
        ex.map(math.sqrt, [1.0])
    ex.close()  # idempotent
