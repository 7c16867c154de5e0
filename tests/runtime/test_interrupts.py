"""Interrupting a real ``alloc`` run: one line, status 130, within 2 s, nothing written, no process left.

Each case starts ``alloc uncertainty --samples 1000`` (minutes of work on
two workers: about 0.4 s per sample serially) as its own process group,
waits until the run is under way (its start line on stderr, printed once
the executor is up; for the process pool also both workers past their
start-up, so that chunks of 125 samples are running and a shutdown that
waited for them would take many seconds), then sends one signal as a
terminal or a service manager would:

* ``int-group``: SIGINT to the whole group (Ctrl-C in a terminal);
* ``int-parent``: SIGINT to the ``alloc`` process only;
* ``term-parent``: SIGTERM to the ``alloc`` process only (``kill PID``);
* ``term-group``: SIGTERM to the whole group (``kill -- -PGID``, systemd).

One more case sends Ctrl-C while the process pool's workers are still
starting (importing their modules, before they can install a handler).

The run must exit with status 130 within 2 s of the signal, print nothing
after its start line but ``alloc: interrupted; nothing was written``, leave
no output folder, and leave no process of its group alive.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups and /proc")

REPO = Path(__file__).resolve().parents[2]
INTERRUPTED = "alloc: interrupted; nothing was written\n"
START_LINE = "alloc: Monte Carlo samples: 1,000 samples, started\n"
#: From the signal to the exit status [s].
EXIT_WITHIN_S = 2.0
#: Generous bounds for slow machines: the run starting, the group emptying after the exit [s].
START_TIMEOUT_S = 90.0
GROUP_GONE_S = 5.0

_NO_DASK = importlib.util.find_spec("distributed") is None
_dask = pytest.mark.skipif(_NO_DASK, reason="dask.distributed is not installed")

#: CPU time each process-pool worker has used when the signal is sent [s]: past its
#: start-up (about 0.3 s) and into its first chunk (whose unpickling imports alloc's
#: Monte Carlo and scipy, about 1.3 s more, then the samples).  Dask's workers are
#: up before the start line, and their chunks are submitted right after it.
BUSY_CPU_S = 1.0
#: The same, for the case of workers still starting: Python is up (a SIGINT before it
#: has installed its handler ends a worker silently) and imports modules.
STARTING_CPU_S = 0.1

#: (executor, how the signal is sent).  Every kind gets Ctrl-C to the group; the
#: pools, where the workers and the parent's shutdown are at stake, also SIGINT to
#: the parent alone and SIGTERM: a SIGTERM to the parent takes the same path in it as
#: SIGINT to the parent (the command maps SIGTERM to KeyboardInterrupt), so Dask,
#: whose cases cost a cluster start each, gets the group's SIGTERM only (where its
#: workers die first and their nannies would restart them).
CASES = [
    pytest.param("serial", "int-group", "working", id="serial-int-group"),
    pytest.param("process", "int-group", "starting", id="process-int-group-starting"),
    pytest.param("process", "int-group", "working", id="process-int-group"),
    pytest.param("process", "int-parent", "working", id="process-int-parent"),
    pytest.param("process", "term-parent", "working", id="process-term-parent"),
    pytest.param("process", "term-group", "working", id="process-term-group"),
    pytest.param("dask", "int-group", "working", id="dask-int-group", marks=_dask),
    pytest.param("dask", "int-parent", "working", id="dask-int-parent", marks=_dask),
    pytest.param("dask", "term-group", "working", id="dask-term-group", marks=_dask),
]


def _group_members(pgid: int) -> dict[int, str]:
    """Live (not zombie) processes of process group ``pgid``: pid -> command line."""
    members = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
            if int(fields[2]) != pgid or fields[0] == "Z":
                continue
            with open(f"/proc/{entry}/cmdline", "rb") as fh:
                members[int(entry)] = fh.read().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, IndexError, ValueError):  # ended meanwhile
            continue
    return members


def _workers(pgid: int) -> list[int]:
    """The spawned worker processes (process pool or Dask) of the group."""
    return [pid for pid, cmd in _group_members(pgid).items() if "spawn_main" in cmd]


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s] (0 once it has ended)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class _Stderr:
    """Reads a process's stderr in a thread (it ends when every process holding the pipe has ended)."""

    def __init__(self, stream) -> None:
        self.text = ""
        self.started = threading.Event()
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            self.text += line
            if line == START_LINE:
                self.started.set()
        self.started.set()  # end of output: stop waiting

    def closed_within(self, seconds: float) -> bool:
        self._thread.join(seconds)
        return not self._thread.is_alive()


def _kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except ProcessLookupError:
        pass


@pytest.mark.parametrize(("kind", "how", "when"), CASES)
def test_interrupt_is_one_line_exit_130_quick_and_leaves_nothing(tmp_path, kind, how, when):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "alloc", "uncertainty", "--samples", "1000", "--executor", kind,
           "--no-figures", "--out", str(out)]
    if kind != "serial":
        cmd += ["--workers", "2"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    env.pop("CI", None)  # stderr is a pipe: progress as plain lines, whatever CI says
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    pgid = proc.pid  # start_new_session: the command leads its own group
    try:
        stderr = _Stderr(proc.stderr)
        assert stderr.started.wait(START_TIMEOUT_S), "no start line"
        assert proc.poll() is None, f"the run ended before it was interrupted: {stderr.text!r}"
        if kind == "process":
            def ready() -> bool:
                workers = _workers(pgid)
                least = STARTING_CPU_S if when == "starting" else BUSY_CPU_S
                return len(workers) >= 2 and all(_cpu_seconds(pid) >= least for pid in workers)

            deadline = time.monotonic() + START_TIMEOUT_S
            while not ready() and time.monotonic() < deadline and proc.poll() is None:
                time.sleep(0.02)
            assert ready(), f"workers did not start: {_group_members(pgid)}"
        if when == "working":
            time.sleep(0.5)  # inside the first samples
        assert proc.poll() is None

        signum = signal.SIGINT if how.startswith("int") else signal.SIGTERM
        sent = time.monotonic()
        if how.endswith("group"):
            os.killpg(pgid, signum)
        else:
            os.kill(proc.pid, signum)
        try:
            code = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{kind}: still running 30 s after {how}")
        took = time.monotonic() - sent

        assert code == 130, (code, stderr.text)
        assert took < EXIT_WITHIN_S, f"{kind}: exit {took:.2f} s after {how}"
        assert stderr.closed_within(GROUP_GONE_S), f"a process still holds stderr: {_group_members(pgid)}"
        assert stderr.text == START_LINE + INTERRUPTED  # no traceback, no log line, from any process
        assert proc.stdout.read() == ""
        assert not out.exists()
        deadline = time.monotonic() + GROUP_GONE_S
        while _group_members(pgid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group_members(pgid), f"processes outlived the run: {_group_members(pgid)}"
    finally:
        _kill_group(pgid)
        proc.wait()
        proc.stdout.close()
        proc.stderr.close()
