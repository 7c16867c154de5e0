"""AtomicWriter: checked before the run, nothing left behind by a failed run, errors that name the user's file."""

from __future__ import annotations

import errno
import os

import pytest
from conftest import assert_message

from alloc.errors import DataFileError
from alloc.runtime.files import AtomicWriter


def test_checking_a_missing_folder_creates_nothing(tmp_path):
    target = tmp_path / "a" / "b" / "out"
    AtomicWriter(target)
    assert not (tmp_path / "a").exists()


def test_the_folder_appears_with_the_first_file_and_stays_after_commit(tmp_path):
    target = tmp_path / "a" / "out"
    with AtomicWriter(target) as w:
        w.write_text("r.json", "{}\n")
    assert (target / "r.json").read_text() == "{}\n" and w.written == [target / "r.json"]
    assert sorted(p.name for p in target.iterdir()) == ["r.json"]  # no temporary or probe file


def test_a_failed_run_removes_the_folders_it_made_and_its_temporary_files(tmp_path):
    target = tmp_path / "a" / "out"
    with pytest.raises(RuntimeError, match="figure failed"), AtomicWriter(target) as w:
        w.write_text("r.json", "{}\n")
        w.path("r.png")
        raise RuntimeError("figure failed")
    assert not (tmp_path / "a").exists()


def test_a_failed_run_keeps_an_existing_folder_and_its_results(tmp_path):
    (tmp_path / "r.json").write_text("good\n")
    with pytest.raises(RuntimeError), AtomicWriter(tmp_path) as w:
        w.write_text("r.json", "half\n")
        raise RuntimeError("late failure")
    assert (tmp_path / "r.json").read_text() == "good\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_discard_removes_stale_files_the_commit_does_not_write(tmp_path):
    for name in ("a.png", "b.png", "keep.txt"):
        (tmp_path / name).write_text("old")
    with AtomicWriter(tmp_path) as w:
        w.discard("a.png", "b.png", "missing.png")
        w.write_text("a.png", "new")
    assert (tmp_path / "a.png").read_text() == "new"  # written by this run: kept
    assert not (tmp_path / "b.png").exists() and (tmp_path / "keep.txt").exists()
    assert w.removed == [tmp_path / "b.png"]


def test_discard_removes_nothing_when_the_run_fails(tmp_path):
    (tmp_path / "b.png").write_text("old")
    with pytest.raises(RuntimeError), AtomicWriter(tmp_path) as w:
        w.discard("b.png")
        raise RuntimeError("failed")
    assert (tmp_path / "b.png").read_text() == "old"


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
def test_an_unwritable_folder_is_named_with_the_users_file_never_a_temporary_name():
    with pytest.raises(DataFileError) as info:
        AtomicWriter("/proc", target="/proc/x.csv")
    assert_message(info, "output file '/proc/x.csv'", "output folder '/proc'", "not writable")
    assert ".tmp" not in str(info.value)
    with pytest.raises(DataFileError) as info:
        AtomicWriter("/proc/alloc-x/y")
    assert_message(info, "output folder '/proc/alloc-x/y'", "cannot be created")


def test_an_os_error_about_a_temporary_file_is_translated(tmp_path):
    """An OSError about a staged file (here: the temporary file vanished) names the file the user asked for."""
    with pytest.raises(DataFileError) as info, AtomicWriter(tmp_path, target="r.npz") as w:
        tmp = w.path("r.npz")
        tmp.unlink()
        with open(tmp, "rb"):
            pass
    assert_message(info, "output file 'r.npz'", "cannot be written", "No such file or directory")
    assert ".tmp" not in str(info.value) and tmp.name not in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_file_where_the_folder_should_be(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(DataFileError, match=r"output folder '.*f' cannot be created"):
        AtomicWriter(tmp_path / "f")


@pytest.mark.parametrize("dtype", ["complex128", "complex64"])
def test_complex_npy_rows_are_refused_not_read_as_their_real_part(tmp_path, dtype, capsys):
    """A complex .npy direction or demand file is refused before any conversion (a float conversion would keep the
    real parts with only a warning), through the loader and through the command line (one line, status 2)."""
    import numpy as np

    from alloc.cli import main
    from alloc.runtime.files import load_rows

    path = tmp_path / "dirs.npy"
    np.save(path, np.array([[1 + 2j, 0, 0], [0, 1, 0]], dtype=dtype))
    with pytest.raises(DataFileError, match=r"holds complex numbers \(dtype complex"):
        load_rows(path, what="directions", key="directions")
    assert main(["scale", "--set", "rotor8", "--directions", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds complex numbers" in err
    np.save(path, np.array([[1.0, 0, 0]]))  # the same file with real numbers is read
    assert load_rows(path, what="directions", key="directions").tolist() == [[1.0, 0.0, 0.0]]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_disk_while_a_report_is_written_prints_one_line_naming_the_file(tmp_path, monkeypatch, capsys):
    """The .npz of a report is written into an open staged file: a full disk raises ENOSPC without a file name
    (here a genuine one, from /dev/full); the error line names the user's file, and nothing is left behind."""
    from alloc.cli import main
    from alloc.rays.verify import VerifyReport

    def to_npz(self, fh):
        with open("/dev/full", "wb") as full:
            full.write(b"x" * 100_000)

    monkeypatch.setattr(VerifyReport, "to_npz", to_npz)
    out = tmp_path / "v"
    status = main(["verify", "--directions", "20", "--single-calls", "2", "--methods", "hrep", "--no-figures", "--quiet",
                   "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2
    assert err == f"alloc: error: output file '{out / 'verify.npz'}' cannot be written: No space left on device\n"
    assert not out.exists()


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS])
def test_a_full_or_read_only_folder_is_refused_before_the_run_naming_the_folder(tmp_path, monkeypatch, code):
    from alloc.runtime import output_set

    def mkstemp(*args, **kwargs):
        raise OSError(code, os.strerror(code), str(tmp_path / ".probe"))

    monkeypatch.setattr(output_set.tempfile, "mkstemp", mkstemp)
    with pytest.raises(DataFileError) as info:
        AtomicWriter(tmp_path, target="x.csv")
    assert_message(info, "output file 'x.csv'", f"output folder '{tmp_path}'", "not writable", os.strerror(code))
    assert ".probe" not in str(info.value)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="a folder without write permission binds root too")
def test_an_unwritable_folder_prints_one_line_naming_the_file(tmp_path, capsys):
    from alloc.cli import main

    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        assert main(["trim", "--counts", "1", "1", "1", "--out", str(folder / "t.csv")]) == 2
    finally:
        folder.chmod(0o755)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"output file '{folder / 't.csv'}'" in err and "not writable: Permission denied" in err
