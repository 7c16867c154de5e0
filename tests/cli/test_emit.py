"""The report protocol and its emitter: one output set or none, --no-figures, the JSON policy, console order, --quiet."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from alloc.cli import main
from alloc.cli._emit import Report, emit, file_writers
from alloc.cli._files import ArraysFile, CsvFile, Figure, JsonFile, TextFile
from alloc.cli._writers import dumps
from alloc.errors import AllocError
from alloc.runtime.output_set import AtomicWriter


def _png(path) -> None:
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + b"fake")


def _broken(path) -> None:
    raise ValueError("a colour map\nwith a second line")


def _files(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_report_s_files_are_written_as_one_set_in_order(tmp_path, capsys):
    report = Report(files=[JsonFile("r.json", {"a": 1}, provenance=False), CsvFile("r.csv", [["x", "y"], [1.5, None]]),
                           TextFile("r.md", "| x |\n"), ArraysFile("r.npz", lambda fh: np.savez(fh, x=np.arange(3))),
                           Figure("r.png", _png)],
                    lines=["first", "second"])
    assert emit(report, AtomicWriter(tmp_path / "out")) == 0
    out = capsys.readouterr().out
    names = ["r.json", "r.csv", "r.md", "r.npz", "r.png"]
    assert out == "first\nsecond\nwrote " + ", ".join(str(tmp_path / "out" / n) for n in names) + "\n"
    files = _files(tmp_path / "out")
    assert sorted(files) == sorted(names)
    assert files["r.csv"] == b"x,y\n1.5,\n" and files["r.md"] == b"| x |\n"
    assert np.load(tmp_path / "out" / "r.npz")["x"].tolist() == [0, 1, 2]


def test_a_figure_that_raises_leaves_the_previous_set_and_is_one_line(tmp_path):
    folder = tmp_path / "out"
    emit(Report(files=[JsonFile("r.json", {"run": 1}), Figure("r.png", _png)]), AtomicWriter(folder), quiet=True)
    before = _files(folder)
    second = Report(files=[JsonFile("r.json", {"run": 2}), JsonFile("new.json", {}), Figure("r.png", _broken)])
    with pytest.raises(AllocError) as info:
        emit(second, AtomicWriter(folder), quiet=True)
    message = str(info.value)
    assert "\n" not in message and "'r.png'" in message and "ValueError: a colour map" in message, message
    assert _files(folder) == before  # no new file, no staged leftovers, the old bytes


def test_a_command_whose_figure_fails_exits_2_with_one_line_and_keeps_its_earlier_report(tmp_path, capsys, monkeypatch):
    argv = ["compare", "--set", "rotor8", "--demands", "200", "--directions", "50", "--methods", "pinv", "direct",
            "--out", str(tmp_path / "c"), "--quiet"]
    assert main(argv) == 0
    before = _files(tmp_path / "c")
    assert "compare.png" in before
    capsys.readouterr()
    monkeypatch.setattr("alloc.plots.plot_compare", lambda *a, **k: _broken(None))
    assert main(argv[:-1]) == 2  # not quiet: still nothing on stdout
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1, captured
    assert captured.err.startswith("alloc: error: figure 'compare.png' could not be drawn (ValueError: a colour map)")
    assert _files(tmp_path / "c") == before


def test_no_figures_draws_none_and_removes_an_earlier_run_s(tmp_path, capsys):
    folder = tmp_path / "out"
    emit(Report(files=[JsonFile("r.json", {}), Figure("r.png", _png)]), AtomicWriter(folder), quiet=True)
    calls = []
    report = Report(files=[JsonFile("r.json", {}), Figure("r.png", calls.append)], lines=["done"])
    assert emit(report, AtomicWriter(folder), figures=False) == 0
    assert calls == [] and sorted(_files(folder)) == ["r.json"]
    assert capsys.readouterr().out == (f"done\nwrote {folder / 'r.json'}\n"
                                       f"removed {folder / 'r.png'} (from an earlier run; not written by this one)\n")


def test_replaces_removes_what_this_run_does_not_write_and_keeps_what_it_does(tmp_path):
    folder = tmp_path / "out"
    emit(Report(files=[TextFile("a.toml", "1"), TextFile("b.toml", "1")]), AtomicWriter(folder), quiet=True)
    emit(Report(files=[TextFile("a.toml", "2")], replaces=("a.toml", "b.toml")), AtomicWriter(folder), quiet=True)
    assert _files(folder) == {"a.toml": b"2"}


def test_the_json_written_is_the_report_s_dict_through_the_one_json_writer(tmp_path):
    data = {"scale": [1.0, math.inf, -math.inf, math.nan], "n": np.int64(3), "x": np.array([0.5, 2.0]), "name": "λ"}
    emit(Report(files=[JsonFile("plain.json", data, provenance=False), JsonFile("report.json", data)]),
         AtomicWriter(tmp_path), quiet=True)
    assert (tmp_path / "plain.json").read_text(encoding="utf-8") == dumps(data)
    plain = json.loads((tmp_path / "plain.json").read_text(encoding="utf-8"))
    assert plain["scale"] == [1.0, None, None, None] and plain["n"] == 3 and plain["x"] == [0.5, 2.0]
    assert plain["non_finite"]["scale[1]"] == "+inf" and plain["non_finite"]["scale[2]"] == "-inf"
    assert "scale[3]" not in plain["non_finite"]  # NaN is a null without an infinity to name
    report = json.loads((tmp_path / "report.json").read_text(encoding="utf-8"))
    provenance = report.pop("provenance")
    assert {"alloc", "packages", "python", "timestamp", "command"} <= set(provenance)
    assert report == plain


def test_console_lines_print_in_order_after_the_files_and_warnings_go_to_stderr(tmp_path, capsys):
    report = Report(files=[TextFile("t.txt", "x")], lines=lambda: ["one", "two\nthree", "four"], warnings=["w1", "w2"], status=1)
    assert emit(report, AtomicWriter(tmp_path)) == 1
    captured = capsys.readouterr()
    assert captured.out == f"one\ntwo\nthree\nfour\nwrote {tmp_path / 't.txt'}\n"
    assert captured.err == "w1\nw2\n"


def test_quiet_prints_nothing_but_the_warnings_and_never_builds_the_lines(tmp_path, capsys):
    def lines():
        raise AssertionError("the console text was built under --quiet")

    report = Report(files=[TextFile("t.txt", "x")], lines=lines, warnings=["alloc optimize: single: no feasible design"], status=1)
    assert emit(report, AtomicWriter(tmp_path), quiet=True) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == "alloc optimize: single: no feasible design\n"
    assert (tmp_path / "t.txt").read_text() == "x"


def test_files_the_user_named_share_a_folder_s_writer_and_are_announced_as_named(tmp_path, capsys):
    a, b, c = tmp_path / "a.json", tmp_path / "a.png", tmp_path / "other" / "c.png"
    writers = file_writers([(a, None), (b, ("png",)), (c, ("png",))])
    assert writers[a] is writers[b] and writers[c] is not writers[a]
    report = Report(files=[JsonFile(a.name, {"k": 1}, provenance=False, target=a), Figure(b.name, _png, target=b),
                           Figure(c.name, _png, target=c)], lines=["table"])
    assert emit(report, writers) == 0
    assert capsys.readouterr().out == f"table\nwrote {a}\nwrote {b}\nwrote {c}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.png", "other"]
    assert sorted(_files(tmp_path / "other")) == ["c.png"]


def test_a_failure_in_one_named_folder_writes_no_file_in_the_other(tmp_path):
    a, c = tmp_path / "x" / "a.json", tmp_path / "y" / "c.png"
    writers = file_writers([(a, None), (c, ("png",))])
    report = Report(files=[JsonFile(a.name, {}, provenance=False, target=a), Figure(c.name, _broken, target=c)])
    with pytest.raises(AllocError, match="figure 'c.png' could not be drawn"):
        emit(report, writers)
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_a_report_refuses_what_emit_cannot_write():
    with pytest.raises(TypeError, match="Report.files holds a str"):
        Report(files=["r.json"])
    with pytest.raises(TypeError, match="status must be an int"):
        Report(status=True)
    with pytest.raises(ValueError, match="no output writer for r.json"):
        emit(Report(files=[JsonFile("r.json", {})]), None)
