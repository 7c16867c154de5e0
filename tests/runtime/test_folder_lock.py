"""The output folder's lock: its wait, its message, its fallback without flock, and a lock file left by an ended run."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest
from conftest import assert_message

from alloc.errors import DataFileError, InputError
from alloc.runtime import folder_lock
from alloc.runtime.folder_lock import DEFAULT_LOCK_WAIT_S, LOCK_NAME, LOCK_WAIT_ENV, FolderLock, lock_wait


def this_boot() -> str | None:
    """Linux's id of this boot, read here, or None where the system has none."""
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text(encoding="ascii").strip() or None
    except OSError:
        return None


def test_the_wait_comes_from_the_environment_and_a_bad_value_names_the_variable(monkeypatch):
    monkeypatch.delenv(LOCK_WAIT_ENV, raising=False)
    assert lock_wait() == DEFAULT_LOCK_WAIT_S == 10.0
    monkeypatch.setenv(LOCK_WAIT_ENV, "2.5")
    assert lock_wait() == 2.5
    for bad in ("-1", "nan", "inf", "soon"):
        monkeypatch.setenv(LOCK_WAIT_ENV, bad)
        with pytest.raises(InputError) as info:
            lock_wait()
        assert_message(info, "ALLOC_LOCK_WAIT", "seconds >= 0", f"'{bad}'")


def test_a_held_lock_names_its_holder_and_is_gone_with_its_file_on_release(tmp_path):
    lock = FolderLock(tmp_path, wait=0)
    holder = json.loads((tmp_path / LOCK_NAME).read_text())
    assert holder["pid"] == os.getpid() and holder["host"] == os.uname().nodename and lock.held
    with pytest.raises(DataFileError) as info:
        FolderLock(tmp_path, wait=0.1)  # a second open file: flock excludes it even in this process
    assert_message(info, f"output folder '{tmp_path}'", "in use", "another writer of this thread", "commit or abort it",
                   "one writer", "different folders")
    assert folder_lock._describe(holder | {"thread": -1}) == "another writer of this process (commit or abort it first)"
    assert folder_lock._describe(holder | {"pid": 1}) == (
        f"another alloc run (pid 1 on {holder['host']}, since {holder['started']}: {holder['command']})")
    lock.release()
    assert not lock.held and not (tmp_path / LOCK_NAME).exists()
    lock.release()  # twice: nothing happens
    FolderLock(tmp_path, wait=0).release()


def test_a_lock_file_replaced_after_it_was_opened_is_not_trusted(tmp_path, monkeypatch):
    """Its holder removes the lock file on release: a run that had opened the old file locks a file nobody else
    sees, so it checks that the name still leads to what it locked and tries again otherwise."""
    real_flock = folder_lock.fcntl.flock
    swapped = []

    def flock(fd, op):
        real_flock(fd, op)
        if not swapped and op & folder_lock.fcntl.LOCK_EX:
            swapped.append(True)
            os.unlink(tmp_path / LOCK_NAME)  # as a release by the previous holder would, just after our open
            (tmp_path / LOCK_NAME).write_text("")

    monkeypatch.setattr(folder_lock.fcntl, "flock", flock)
    lock = FolderLock(tmp_path, wait=0)
    assert os.path.samestat(os.fstat(lock._fd), os.stat(tmp_path / LOCK_NAME))
    lock.release()


def test_without_flock_the_lock_is_an_exclusive_file_with_host_boot_and_pid(tmp_path, monkeypatch):
    monkeypatch.setattr(folder_lock, "fcntl", None)
    lock = FolderLock(tmp_path, wait=0)
    assert lock.kind == "exclusive-file"
    holder = json.loads((tmp_path / LOCK_NAME).read_text())
    assert holder["pid"] == os.getpid() and holder["boot_id"] == this_boot()
    with pytest.raises(DataFileError, match=r"is in use by another writer of this thread"):
        FolderLock(tmp_path, wait=0)
    import threading

    errors = []

    def second():
        try:
            FolderLock(tmp_path, wait=0)
        except DataFileError as exc:
            errors.append(str(exc))

    thread = threading.Thread(target=second)
    thread.start()
    thread.join(10)
    assert len(errors) == 1 and errors[0].endswith(f"if no alloc run holds it, remove '{tmp_path / LOCK_NAME}')"), errors
    assert "another writer of this process" in errors[0]
    lock.release()
    assert sorted(os.listdir(tmp_path)) == []  # neither the lock nor its temporary file


@pytest.mark.parametrize("case", ["dead pid", "earlier boot", "other host", "unreadable"])
def test_an_exclusive_lock_file_is_taken_over_only_when_its_holder_ended_on_this_host(tmp_path, monkeypatch, case):
    monkeypatch.setattr(folder_lock, "fcntl", None)
    holder = {"pid": os.getpid(), "host": os.uname().nodename, "boot_id": this_boot(), "started": "x"}
    if case == "dead pid":
        holder["pid"] = 4_194_304 + 17  # above Linux's largest pid: no process has it
    elif case == "earlier boot":
        monkeypatch.setattr(folder_lock, "_boot_id", lambda: "this-boot")
        holder["boot_id"] = "an-earlier-boot"
    elif case == "other host":
        holder["host"] = "another-host.example"
    (tmp_path / LOCK_NAME).write_text("{" if case == "unreadable" else json.dumps(holder))
    if case in ("other host", "unreadable"):
        with pytest.raises(DataFileError, match=r"is in use by another alloc run"):
            FolderLock(tmp_path, wait=0)
        return
    lock = FolderLock(tmp_path, wait=0)
    assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    lock.release()


def test_a_file_system_without_flock_falls_back_to_the_exclusive_file(tmp_path, monkeypatch):
    def no_flock(fd, op):
        raise OSError(errno.ENOLCK, os.strerror(errno.ENOLCK))

    monkeypatch.setattr(folder_lock.fcntl, "flock", no_flock)
    lock = FolderLock(tmp_path, wait=0)
    assert lock.kind == "exclusive-file" and (tmp_path / LOCK_NAME).exists()
    lock.release()
    assert not (tmp_path / LOCK_NAME).exists()


def test_a_forked_childs_copy_does_not_release_the_parents_lock(tmp_path):
    lock = FolderLock(tmp_path, wait=0)
    pid = os.fork()
    if pid == 0:  # the child: releasing its copy must leave the parent's lock and file alone
        lock.release()
        os._exit(0)
    os.waitpid(pid, 0)
    assert (tmp_path / LOCK_NAME).exists()
    with pytest.raises(DataFileError, match="is in use"):
        FolderLock(tmp_path, wait=0)
    lock.release()


def test_a_lock_file_that_cannot_be_made_names_it(tmp_path, monkeypatch):
    real_open = os.open

    def full(path, *args, **kwargs):
        if str(path).endswith(LOCK_NAME):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(folder_lock.os, "open", full)
    with pytest.raises(DataFileError) as info:
        FolderLock(tmp_path, wait=0)
    assert_message(info, f"output folder '{tmp_path}'", f"lock file '{tmp_path / LOCK_NAME}'", "cannot be made",
                   "No space left on device")


@pytest.mark.parametrize("held", [True, False])
def test_another_users_lock_file_is_locked_read_only_and_removed_only_when_nobody_holds_it(tmp_path, monkeypatch, held):
    """A lock file this user may not write (another user's run made it): held, it names its holder; not held, it was
    left by a killed run and is replaced by this run's."""
    other = FolderLock(tmp_path, wait=0)
    if not held:
        other._fd, fd = None, other._fd
        os.close(fd)  # as a SIGKILL would: the kernel lets go, the file stays
        other._record = None
        (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": 1, "host": "another user's run"}))
    real_open = os.open

    def no_write(path, flags, *args):  # that user's file may not be written; a new one may
        if str(path).endswith(LOCK_NAME) and flags & os.O_RDWR and os.path.exists(path) \
                and (held or "another user" in open(path).read()):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
        return real_open(path, flags, *args)

    monkeypatch.setattr(folder_lock.os, "open", no_write)
    if held:
        with pytest.raises(DataFileError, match="is in use by another writer of this thread"):
            FolderLock(tmp_path, wait=0)
        other.release()
        return
    lock = FolderLock(tmp_path, wait=0)
    assert lock.held and json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    lock.release()


def test_a_second_lock_of_the_same_thread_is_refused_at_once_and_another_thread_waits(tmp_path):
    """Waiting on the lock this very thread holds cannot end: refused without waiting; another thread gets it on release."""
    import threading
    import time

    lock = FolderLock(tmp_path, wait=0)
    start = time.monotonic()
    with pytest.raises(DataFileError, match=r"in use by another writer of this thread \(commit or abort it first\); "
                                            r"write both outputs through one writer, or into different folders"):
        FolderLock(tmp_path, wait=30)
    assert time.monotonic() - start < 5
    got = []
    waiter = threading.Thread(target=lambda: got.append(FolderLock(tmp_path, wait=30)))
    waiter.start()
    time.sleep(0.3)
    assert not got
    lock.release()
    waiter.join(10)
    assert got and got[0].held
    got[0].release()
