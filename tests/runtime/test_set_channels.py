"""A loaded set carries its file's channel names and units: the round trip, absent ones, refusals, one read per run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import assert_message

from alloc.cli import main
from alloc.errors import InputError, ShapeError
from alloc.geometry import AttainableMomentSet
from alloc.runtime.files import load_set

B = [[1.0, 0.0, 0.5], [0.0, 1.0, 0.5]]
LIMITS = ([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])


def test_a_set_file_s_channels_and_units_survive_load_to_dict_and_load_again(tmp_path):
    ams = load_set("admire")
    assert ams.channels == ("C_l", "C_m", "C_n")
    assert ams.units == {"C_l": "1", "C_m": "1", "C_n": "1", "u": "rad"}
    path = tmp_path / "again.json"
    path.write_text(json.dumps(ams.to_dict()))
    again = load_set(path)
    assert again.channels == ams.channels and again.units == ams.units
    np.testing.assert_array_equal(again.B, ams.B)
    np.testing.assert_array_equal(again.origin, ams.origin)


def test_a_set_without_channels_or_units_has_none_and_writes_none():
    ams = AttainableMomentSet(B, *LIMITS)
    assert ams.channels is None and ams.units is None
    assert set(ams.to_dict()) == {"B", "u_min", "u_max", "origin"}


def test_a_csv_set_names_its_channels_and_states_no_units(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("a,b,u_min,u_max\n1,0,-1,1\n0,1,-1,1\n0.5,0.5,-1,1\n")
    ams = load_set(path)
    assert ams.channels == ("a", "b") and ams.units is None


def test_the_units_are_a_copy():
    ams = AttainableMomentSet(B, *LIMITS, units={"x": "1"})
    ams.units["x"] = "m"
    assert ams.units == {"x": "1"}


@pytest.mark.parametrize(
    ("channels", "units", "error", "parts"),
    [
        (["x"], None, ShapeError, ("channels", "1 names", "k = 2", "row of B")),
        (["x", "y", "z"], None, ShapeError, ("channels", "3 names", "k = 2", "row of B")),
        ("xy", None, InputError, ("channels", "sequence of 2 names", "str")),
        (["x", ""], None, InputError, ("channels", "non-empty strings", "''")),
        (["x", 3], None, InputError, ("channels", "non-empty strings", "got 3")),
        (None, ["m"], InputError, ("units", "mapping of names to unit texts", "list")),
        (None, {"x": 1}, InputError, ("units", "unit texts", "'x': 1")),
    ],
)
def test_wrong_channels_or_units_are_refused_by_name(channels, units, error, parts):
    with pytest.raises(error) as info:
        AttainableMomentSet(B, *LIMITS, channels=channels, units=units)
    assert_message(info, *parts)


def test_a_set_file_with_the_wrong_number_of_channels_is_refused_naming_the_file(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"B": B, "u_min": LIMITS[0], "u_max": LIMITS[1], "channels": ["x"]}))
    with pytest.raises(ShapeError, match=r"set file '.*bad\.json': channels has 1 names; expected k = 2"):
        load_set(path)
    assert main(["compare", "--set", str(path), "--out", str(tmp_path / "c")]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "channels has 1 names; expected k = 2" in captured.err
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "--set", "admire", "--demands", "100", "--directions", "20", "--methods", "pinv", "--no-figures", "--quiet"],
        ["simulate", "--set", "admire", "--method", "pinv", "--sequence", "ramp", "--amplitude", "0.01", "--duration", "0.05",
         "--range-per-s", "1", "--no-figures", "--quiet"],
        ["allocate", "--set", "admire", "--demands", "{tmp}/d.json", "--out", "{tmp}/a.json"],
    ],
)
def test_a_command_reads_its_set_file_once_and_reports_its_channels_and_units(argv, tmp_path, monkeypatch):
    from alloc.runtime import set_files

    reads = []
    real = set_files.read_set_file
    monkeypatch.setattr(set_files, "read_set_file", lambda path: reads.append(path) or real(path))
    (tmp_path / "d.json").write_text(json.dumps({"demands": [[0.01, 0.0, 0.0]]}))
    argv = [a.format(tmp=tmp_path) for a in argv]
    if argv[0] != "allocate":
        argv += ["--out", str(tmp_path / "o")]
    assert main(argv) == 0
    assert len(reads) == 1, reads
    written = tmp_path / "a.json" if argv[0] == "allocate" else tmp_path / "o" / f"{argv[0]}.json"
    data = json.loads(written.read_text(encoding="utf-8"))
    assert data["units"] == {"C_l": "1", "C_m": "1", "C_n": "1", "u": "rad"}
    if argv[0] != "allocate":
        assert data["channels"] == ["C_l", "C_m", "C_n"]
