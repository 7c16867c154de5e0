"""Workers bounded, killed workers reported in one line, pool workers that end with their parent."""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from alloc.errors import InputError, WorkerLostError
from alloc.runtime.executor import MAX_WORKERS_PER_CORE, make_executor, max_workers


def test_workers_are_bounded():
    assert max_workers() == MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)
    with pytest.raises(InputError, match=rf"workers must be at most {max_workers()} \({MAX_WORKERS_PER_CORE} per core, .* cores here\); got 100000"):
        make_executor("process", workers=100_000)
    make_executor("process", workers=max_workers()).close()  # the bound itself is allowed (no process starts until a map)


def test_a_killed_worker_is_one_clear_error_and_the_next_map_works():
    with make_executor("process", workers=2) as ex:
        with pytest.raises(WorkerLostError, match=r"a worker of the process executor was lost \(BrokenProcessPool"):
            ex.map(functools.partial(os._exit), [3, 3, 3, 3])  # each worker dies abruptly, as under the OOM killer
        assert ex.map(abs, [-1, -2, -3]) == [1, 2, 3]  # a fresh pool


def test_the_command_line_refuses_too_many_workers(capsys):
    from alloc.cli import main

    assert main(["uncertainty", "--workers", "100000", "--no-figures", "--out", "/tmp/never-written"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "workers must be at most" in err


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie still answers kill(0): read its state
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_pool_workers_end_when_their_parent_is_killed(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent("""
        import os, time
        from alloc.runtime.executor import make_executor
        if __name__ == "__main__":
            ex = make_executor("process", workers=2)
            ex.map(abs, [1, 2, 3, 4])           # starts the pool
            for p in ex._pool._processes:        # the worker pids
                print(p, flush=True)
            print("ready", flush=True)
            ex.map(time.sleep, [60, 60])         # busy until killed
    """))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    pids = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline().strip()
        if line == "ready" or not line:
            break
        pids.append(int(line))
    assert len(pids) == 2
    time.sleep(0.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.2)
    assert not any(_alive(p) for p in pids), "pool workers outlived their killed parent"
