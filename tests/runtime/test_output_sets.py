"""Outputs replaced as a set: a failed commit leaves the previous set byte-identical; killed runs' leftovers are cleaned; SIGTERM is Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from alloc.errors import DataFileError
from alloc.runtime import files
from alloc.runtime.files import STAGING_TAG, AtomicWriter, remove_stale_staging


def _write_set(folder: Path, tag: str) -> None:
    with AtomicWriter(folder) as w:
        w.write_text("report.json", f'{{"run": "{tag}"}}')
        w.write_text("figure.png", f"png of {tag}")
        w.write_text("table.csv", f"csv of {tag}")


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("fail_at", [0, 1, 2])
def test_a_failed_commit_leaves_the_previous_set_byte_identical(tmp_path, monkeypatch, fail_at):
    _write_set(tmp_path, "one")
    before = _snapshot(tmp_path)
    real = os.replace
    calls = {"n": 0}

    def flaky(src, dst):
        if str(src).endswith(".tmp"):
            if calls["n"] == fail_at:
                raise OSError(28, "No space left on device")
            calls["n"] += 1
        return real(src, dst)

    monkeypatch.setattr(files.os, "replace", flaky)
    with pytest.raises(DataFileError, match=r"cannot be written: No space left on device"):
        _write_set(tmp_path, "two")
    assert _snapshot(tmp_path) == before  # the previous set, complete, and no temporary or backup file left


def test_a_new_file_placed_before_the_failure_is_removed_again(tmp_path, monkeypatch):
    real = os.replace
    seen = []

    def flaky(src, dst):
        seen.append(dst)
        if len(seen) == 2:
            raise OSError(5, "Input/output error")
        return real(src, dst)

    monkeypatch.setattr(files.os, "replace", flaky)
    with pytest.raises(DataFileError):
        _write_set(tmp_path / "fresh", "one")
    assert not (tmp_path / "fresh").exists() or list((tmp_path / "fresh").iterdir()) == []


def _dead_pid() -> int:
    pid = 4_000_000
    while True:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return pid
        except PermissionError:
            pass
        pid += 1


def test_leftovers_of_killed_runs_are_removed_and_live_ones_kept(tmp_path):
    dead = tmp_path / f".verify.json.{STAGING_TAG}{_dead_pid()}-abc123.tmp"
    backup = tmp_path / f".verify.png.{STAGING_TAG}{_dead_pid()}-x.bak"
    live = tmp_path / f".verify.json.{STAGING_TAG}{os.getppid()}-def456.tmp"
    other = tmp_path / ".notes.tmp"  # not a writer's name: never touched
    for p in (dead, backup, live, other):
        p.write_text("x")
    writer = AtomicWriter(tmp_path)
    assert sorted(writer.cleaned) == sorted([dead, backup])
    assert live.exists() and other.exists() and not dead.exists()
    assert remove_stale_staging(tmp_path / "missing") == []


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    """A long verify run killed with SIGTERM exits 130, writes nothing and leaves the earlier report and no temporary file."""
    out = tmp_path / "v"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    base = [sys.executable, "-m", "alloc", "verify", "--out", str(out), "--no-figures", "--quiet"]
    subprocess.run(base + ["--directions", "50", "--methods", "hrep"], check=True, env=env, timeout=120)
    before = _snapshot(out)
    proc = subprocess.Popen([sys.executable, "-m", "alloc", "verify", "--out", str(out), "--no-figures",
                             "--directions", "200000", "--methods", "scipy"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True)
    deadline = time.monotonic() + 90
    line = ""
    while "LP solves" not in line and time.monotonic() < deadline:  # the stage's start line: the run is under way
        line = proc.stderr.readline()
        if not line and proc.poll() is not None:
            break
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted; nothing was written" in err and "Traceback" not in err
    assert _snapshot(out) == before
