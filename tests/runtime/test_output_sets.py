"""Outputs replaced as a set: a failed commit leaves the previous set byte-identical; SIGTERM is Ctrl-C.

The lock, the journal and crashes at every step are in test_output_set_crashes.py."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import assert_message

from alloc.errors import DataFileError
from alloc.runtime import files
from alloc.runtime.files import AtomicWriter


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


def test_a_full_disk_when_the_staged_files_are_flushed_names_the_file_and_keeps_the_previous_set(tmp_path, monkeypatch):
    from alloc.runtime import output_set

    _write_set(tmp_path, "one")
    before = _snapshot(tmp_path)

    def fsync(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(output_set.os, "fsync", fsync)
    with pytest.raises(DataFileError) as info:
        _write_set(tmp_path, "two")
    assert_message(info, f"output file '{tmp_path / 'report.json'}'", "cannot be written", "No space left on device")
    assert _snapshot(tmp_path) == before
