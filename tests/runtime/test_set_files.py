"""Set files as users hold them: built-in names, MATLAB .mat (QCAT's names) and CSV give the same set as the JSON file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_message
from scipy import io as sio

from alloc.cli import main
from alloc.errors import DataFileError, OriginOutsideError
from alloc.runtime.data import builtin_set_path, builtin_sets
from alloc.runtime.files import load_set
from alloc.runtime.set_files import read_set_file, set_file_path


def _json(name: str) -> dict:
    return json.loads(builtin_set_path(name).read_text())


def _same_set(a, b) -> None:
    """Bit-identical inputs give a bit-identical set: B, limits, origin and the facets built from them."""
    for key in ("B", "u_min", "u_max", "origin"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    assert np.array_equal(a.normals, b.normals) and np.array_equal(a.offsets, b.offsets)


def _write_csv(path: Path, data: dict, *, names: bool, origin: bool) -> None:
    B = np.asarray(data["B"], dtype=float)
    channels = data.get("channels") or [f"c{i}" for i in range(B.shape[0])]
    head = (["effector"] if names else []) + list(channels) + ["u_min", "u_max"]
    lines = [",".join(head)]
    for j in range(B.shape[1]):
        cells = [repr(float(x)) for x in B[:, j]] + [repr(float(data["u_min"][j])), repr(float(data["u_max"][j]))]
        lines.append(",".join(([f"u{j + 1}"] if names else []) + cells))
    if origin:
        lines.append(",".join(["origin"] + [repr(float(x)) for x in data["origin"]] + ["", ""]))
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("name", builtin_sets())
def test_every_built_in_set_loads_by_name_as_from_its_file(name):
    """Before: load_set('admire') failed while --set admire worked."""
    _same_set(load_set(name), load_set(builtin_set_path(name)))
    assert set_file_path(name) == builtin_set_path(name)


def test_an_existing_file_wins_over_a_built_in_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("rotor8").write_text(json.dumps({"B": [[1, 0], [0, 1]], "u_min": [-1, -1], "u_max": [1, 1]}))
    assert load_set("rotor8").m == 2 and set_file_path("rotor8") == Path("rotor8")


@pytest.mark.parametrize("name", ["admire", "rotor8"])
@pytest.mark.parametrize("layout", ["qcat", "underscore", "plim", "columns"])
def test_a_mat_file_gives_the_json_file_s_set(tmp_path, name, layout):
    data = _json(name)
    B, lo, hi = np.array(data["B"], float), np.array(data["u_min"], float), np.array(data["u_max"], float)
    variables = {"B": B}
    if layout == "qcat":
        variables |= {"umin": lo, "umax": hi}
    elif layout == "underscore":
        variables |= {"u_min": lo, "u_max": hi}
    elif layout == "plim":
        variables |= {"plim": np.column_stack([lo, hi])}
    else:  # MATLAB column vectors, as QCAT's demos make them
        variables |= {"umin": lo[:, None], "umax": hi[:, None]}
    if "origin" in data:
        variables["origin"] = np.array(data["origin"], float)[:, None]
    variables["channels"] = np.array(data.get("channels") or [f"c{i}" for i in range(B.shape[0])], dtype=object)
    path = tmp_path / f"{name}.mat"
    sio.savemat(path, variables)
    _same_set(load_set(path), load_set(name))
    assert read_set_file(path).channels == tuple(data.get("channels") or [f"c{i}" for i in range(B.shape[0])])


@pytest.mark.parametrize("name", ["admire", "rotor8", "f18_harv"])
@pytest.mark.parametrize("names", [True, False])
def test_a_csv_file_gives_the_json_file_s_set(tmp_path, name, names):
    data = _json(name)
    path = tmp_path / f"{name}.csv"
    _write_csv(path, data, names=names or "origin" in data, origin="origin" in data)
    _same_set(load_set(path), load_set(name))
    assert read_set_file(path).channels == tuple(data.get("channels") or [f"c{i}" for i in range(len(data["B"]))])


def test_a_csv_origin_outside_the_set_is_the_set_s_error_naming_the_file(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("effector,a,b,u_min,u_max\nu1,1,0,-1,1\nu2,0,1,-1,1\norigin,3,0,,\n")
    with pytest.raises(OriginOutsideError) as info:
        load_set(path)
    assert_message(info, "set file", "s.csv", "origin", "outside")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a,b,lo,hi\n1,0,-1,1\n", r"the header must be \[effector,\] channel names \(at least two\), u_min, u_max; got 'a,b,lo,hi'"),
        ("a,u_min,u_max\n1,-1,1\n", r"the header must be"),
        ("a,b,u_min,u_max\n1,0,-1\n", r"line 2 has 3 cells; the header has 4"),
        ("a,b,u_min,u_max\n1,x,-1,1\n", r"line 2, column 'b' is 'x', not a number"),
        ("a,b,u_min,u_max\n", r"has a header but no effector rows"),
        ("effector,a,b,u_min,u_max\nu1,1,0,-1,1\norigin,0,0,-1,\n", r"line 3, the origin row, must leave u_min and u_max empty"),
        ("", r"is empty; expected a header"),
    ],
)
def test_csv_layout_errors_name_the_file_and_the_line(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DataFileError, match=message):
        load_set(path)


def test_mat_layout_errors_name_what_the_file_holds(tmp_path):
    path = tmp_path / "bad.mat"
    sio.savemat(path, {"A": np.eye(3), "lim": np.ones((3, 2))})
    with pytest.raises(DataFileError, match=r"holds A, lim; expected B with umin and umax \(QCAT's names\), u_min and u_max, or plim"):
        load_set(path)
    sio.savemat(path, {"B": np.eye(3), "umin": -np.ones(3)})
    with pytest.raises(DataFileError, match=r"holds B, umin; expected the limits as umin and umax"):
        load_set(path)
    sio.savemat(path, {"B": np.eye(3) + 1j, "umin": -np.ones(3), "umax": np.ones(3)})
    with pytest.raises(DataFileError, match=r"B must be real; it holds complex numbers"):
        load_set(path)
    sio.savemat(path, {"B": np.eye(3), "plim": np.ones((3, 3))})
    with pytest.raises(DataFileError, match=r"plim must be m x 2 \(\[min max\] per effector\); got shape \(3, 3\)"):
        load_set(path)
    # MATLAB's v7.3 header: 116 bytes of text, 8 of subsystem offset, version 0x0200, endian mark, then HDF5
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Thu Dec 24 08:00:00 2026 HDF5 schema 1.00 .".ljust(116)
    path.write_bytes(header + bytes(8) + b"\x00\x02IM" + bytes(400))
    with pytest.raises(DataFileError, match=r"is a MATLAB v7.3 \(HDF5\) file, which scipy.io.loadmat cannot read; save it with "):
        load_set(path)
    path.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(DataFileError, match=r"bad\.mat' is not a readable MATLAB \.mat file"):
        load_set(path)
    with pytest.raises(DataFileError, match=r"does not exist"):
        load_set(tmp_path / "missing.mat")
    with pytest.raises(DataFileError, match=r"unknown ending '\.xlsx'; expected one of \.json, \.mat, \.csv"):
        load_set(tmp_path / "set.xlsx")


def test_the_command_line_reads_a_mat_set_and_names_its_channels(tmp_path, capsys):
    data = _json("admire")
    path = tmp_path / "admire.mat"
    sio.savemat(path, {"B": np.array(data["B"]), "umin": np.array(data["u_min"]), "umax": np.array(data["u_max"]),
                       "channels": np.array(data["channels"], dtype=object)})
    dirs = tmp_path / "d.json"
    dirs.write_text(json.dumps({"directions": [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]}))
    assert main(["scale", "--set", str(path), "--directions", str(dirs), "--out", str(tmp_path / "s.json")]) == 0
    via_mat = json.loads((tmp_path / "s.json").read_text())
    assert main(["scale", "--set", "admire", "--directions", str(dirs), "--out", str(tmp_path / "t.json")]) == 0
    via_name = json.loads((tmp_path / "t.json").read_text())
    assert via_mat["scale"] == via_name["scale"]
    capsys.readouterr()
    assert main(["verify", "--set", str(path), "--channels", "n_z", "--out", str(tmp_path / "v")]) == 2
    assert "its own channels (C_l, C_m, C_n)" in capsys.readouterr().err


def test_the_docs_csv_example_is_the_docs_json_example(tmp_path):
    """docs/file-formats.md shows one set as JSON and as CSV: both load to the same set."""
    import re

    text = (Path(__file__).resolve().parents[2] / "docs" / "file-formats.md").read_text()
    json_block = next(b for b in re.findall(r"```json\n(.*?)```", text, re.S) if "set-file example" in b)
    csv_block = next(b for b in re.findall(r"```csv\n(.*?)```", text, re.S) if "u_min" in b)
    (tmp_path / "a.json").write_text(json_block)
    (tmp_path / "a.csv").write_text(csv_block)
    _same_set(load_set(tmp_path / "a.csv"), load_set(tmp_path / "a.json"))
    assert read_set_file(tmp_path / "a.csv").channels == read_set_file(tmp_path / "a.json").channels == ("C_l", "C_m", "C_n")
