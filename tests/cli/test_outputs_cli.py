"""What the commands write and refuse: allocation conventions, units, output paths, progress lines, sample-free plants."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose

from alloc import boundary_scale, direct_allocation
from alloc.aircraft import hover_ams, load_plant
from alloc.cli import main
from alloc.controllability.uncertainty import analyse_uncertainty
from alloc.errors import InputError
from alloc.runtime.data import builtin_set_path
from alloc.runtime.files import load_set

ROTOR8 = load_set(builtin_set_path("rotor8"))


def run_cli(argv: list[str]) -> int:
    """The exit status of ``alloc argv``, whether main returns it or argparse exits."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("alloc: error: ")
    return err[0]


# ------------------------------------------------------------ alloc allocate
@pytest.fixture
def demands(tmp_path: Path) -> tuple[Path, np.ndarray]:
    rows = np.array([[0.1, 0.0, 0.0], [5.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # inside, outside, zero, inside
    path = tmp_path / "demands.json"
    path.write_text(json.dumps({"demands": rows.tolist()}))
    return path, rows


def test_allocate_json_has_no_inf_strings_a_scaled_status_and_one_convention(demands, tmp_path):
    path, rows = demands
    out = tmp_path / "u.json"
    assert main(["allocate", "--set", "rotor8", "--demands", str(path), "--out", str(out)]) == 0
    text = out.read_text()
    assert '"inf"' not in text and "Infinity" not in text and "NaN" not in text
    data = json.loads(text)
    lam = boundary_scale(ROTOR8, rows[[0, 1, 3]])
    assert lam[1] < 1 < lam[0] and lam[2] > 1  # the second demand lies outside the AMS
    assert data["scale"][2] is None  # the zero demand: no ray
    assert_allclose([data["scale"][i] for i in (0, 1, 3)], lam, rtol=1e-12)
    assert data["status"] == ["optimal", "scaled", "optimal", "optimal"]
    # one convention: demand and achieved both absolute, achieved = B u = origin + min(λ, 1) (demand - origin)
    assert data["convention"].startswith("absolute moment coordinates, as B u")
    assert_allclose(data["origin"], ROTOR8.origin)
    assert_allclose(data["demand"], ROTOR8.origin + rows, rtol=0, atol=0)
    factor = np.array([1.0, lam[1], 0.0, 1.0])
    assert_allclose(data["achieved"], ROTOR8.origin + factor[:, None] * rows, atol=1e-14)
    assert_allclose(np.array(data["u"]) @ ROTOR8.B.T, data["achieved"], atol=1e-12)
    assert data["units"] == {"n_z": "1", "p_dot": "rad/s^2", "r_dot": "rad/s^2", "u": "omega^2/omega_max^2"}  # the set file's
    assert set(data["notes"]) == {"scale", "status", "residual"}


def test_allocate_csv_leaves_the_zero_demand_scale_empty(demands, tmp_path):
    path, rows = demands
    out = tmp_path / "u.csv"
    assert main(["allocate", "--set", "rotor8", "--demands", str(path), "--out", str(out)]) == 0
    table = list(csv.DictReader(io.StringIO(out.read_text())))
    assert [r["status"] for r in table] == ["optimal", "scaled", "optimal", "optimal"]
    assert table[2]["scale"] == "" and float(table[1]["scale"]) == pytest.approx(boundary_scale(ROTOR8, rows[1])[0], rel=1e-12)
    assert float(table[1]["demand_0"]) == 6.0


def test_allocation_result_outcome_tells_scaled_demands_apart():
    res = direct_allocation(ROTOR8, [[0.1, 0.0, 0.0], [5.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert list(res.status) == ["optimal"] * 3  # the solves all succeeded ...
    assert list(res.outcome) == ["optimal", "scaled", "optimal"]  # ... but the second demand was scaled back


# ------------------------------------------------------------ output paths
@pytest.mark.parametrize("command", ["allocate", "scale"])
def test_an_unwritable_out_file_is_named_as_given_before_any_work(command, demands, capsys):
    path, _ = demands
    flag = "--demands" if command == "allocate" else "--directions"
    rows = path.with_name("rows.json")
    rows.write_text(json.dumps([[1.0, 0.0, 0.0]]))
    assert run_cli([command, "--set", "rotor8", flag, str(rows), "--out", "/proc/x.csv"]) == 2
    line = one_error_line(capsys)
    assert line.startswith("alloc: error: output file '/proc/x.csv': ") and ".tmp" not in line


def test_out_with_a_wrong_ending_is_refused_before_any_work(demands, capsys):
    path, _ = demands
    assert run_cli(["allocate", "--set", "rotor8", "--demands", str(path), "--out", str(path.with_name("u.txt"))]) == 2
    assert "must end in .csv or .json" in one_error_line(capsys)


def test_ams_checks_its_out_file_before_printing_its_table(capsys):
    assert run_cli(["ams", "--out", "/proc/x.json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("alloc: error: output file '/proc/x.json': output folder '/proc' ")
    assert captured.err.count("\n") == 1


def test_a_failed_run_leaves_no_output_folder_behind(tmp_path, capsys):
    """The failure comes after the output folder was checked (a method that does not apply to a k = 4 set)."""
    out = tmp_path / "new" / "verify-out"
    argv = ["verify", "--channels", "n_z", "p_dot", "q_dot", "r_dot", "--methods", "triangles", "--out", str(out)]
    assert run_cli(argv) == 2
    assert "'triangles' does not apply to this set (k = 4" in one_error_line(capsys)
    assert not (tmp_path / "new").exists()


def test_no_figures_removes_the_figures_of_an_earlier_run(tmp_path, capsys):
    out = tmp_path / "v"
    out.mkdir()
    for name in ("verify_scale.png", "verify_time.png", "verify_error.png", "notes.png"):
        (out / name).write_bytes(b"stale")
    argv = ["verify", "--directions", "30", "--methods", "hrep", "--single-calls", "5", "--no-figures", "--out", str(out)]
    assert main(argv) == 0
    assert sorted(p.name for p in out.iterdir()) == ["notes.png", "verify.json", "verify.npz"]  # not the command's: kept
    printed = capsys.readouterr().out
    assert "removed " in printed and "verify_scale.png" in printed and "(from an earlier run; not written by this one)" in printed


def test_a_failed_run_removes_no_figure(tmp_path, capsys):
    out = tmp_path / "v"
    out.mkdir()
    (out / "verify_scale.png").write_bytes(b"earlier")
    bad = tmp_path / "d.json"
    bad.write_text(json.dumps([[1.0, 0.0]]))
    assert run_cli(["verify", "--directions-file", str(bad), "--no-figures", "--out", str(out)]) == 2
    assert (out / "verify_scale.png").read_bytes() == b"earlier"
    assert f"directions file '{bad}' must have shape (n, 3)" in one_error_line(capsys)  # before any stage began


@pytest.mark.parametrize("value", ["0", "-2", "two"])
def test_workers_must_be_an_integer_of_at_least_one(value, capsys):
    assert run_cli(["uncertainty", "--workers", value]) == 2
    line = one_error_line(capsys)
    assert "argument --workers: expected an integer >= 1; got" in line and value in line and "None" not in line


def test_serial_executor_takes_no_workers(capsys):
    assert run_cli(["uncertainty", "--executor", "serial", "--workers", "2"]) == 2
    assert one_error_line(capsys) == ("alloc: error: --workers 2 needs --executor process or dask; "
                                      "--executor serial runs one sample at a time")


# ------------------------------------------------------------ uncertainty on a sample-free plant
def test_uncertainty_refuses_a_plant_with_nothing_to_sample(tmp_path, capsys):
    out = tmp_path / "u"
    assert run_cli(["uncertainty", "--plant", "quad4", "--out", str(out)]) == 2
    line = one_error_line(capsys)
    assert line.startswith("alloc: error: plant 'quad4' has no [uncertainty] table: nothing to sample")
    assert not out.exists()


def test_analyse_uncertainty_raises_for_a_plant_with_nothing_to_sample():
    with pytest.raises(InputError) as info:
        analyse_uncertainty(load_plant("quad4"), n_samples=3)
    assert_message(info, "plant 'quad4'", "[uncertainty] table", "nothing to sample", "mass_kg")


# ------------------------------------------------------------ units
def test_ams_out_states_its_units_and_keeps_its_numbers(tmp_path, capsys):
    out = tmp_path / "ams.json"
    assert main(["ams", "--channels", "n_z", "p_dot", "r_dot", "--out", str(out)]) == 0
    assert capsys.readouterr().out.rstrip().endswith(f"wrote {out}")
    data = json.loads(out.read_text())
    assert data["units"] == {"n_z": "1", "p_dot": "rad/s^2", "r_dot": "rad/s^2", "u": "rad^2/s^2 (u = omega^2)",
                             "convention": data["units"]["convention"]}
    assert data["units"]["convention"].startswith("SI: every value of a channel is in the unit above")
    plant = load_plant("evtol8")
    channels = ("n_z", "p_dot", "r_dot")
    expected = hover_ams(plant, None, channels)
    assert np.array_equal(data["B"], expected.B) and np.array_equal(data["u_max"], expected.u_max)  # still per omega^2
    assert_allclose(expected.B * plant.omega_max_rad_s**2, ROTOR8.B, rtol=1e-10)  # rotor8 is the same set, normalised
    assert data["channels"] == list(channels) and "omega^2" in data["description"]


def test_rms_json_states_one_units_convention(tmp_path):
    """Requirements and results in the same SI units (the requirement file's deg/s² become rad/s²), stated per channel."""
    out = tmp_path / "r"
    assert main(["rms", "--n-attitude", "2", "2", "--out", str(out), "--no-figures", "--quiet"]) == 0
    text = (out / "rms.json").read_text()
    assert "deg/s" not in text
    data = json.loads(text)
    assert {c: data["units"][c] for c in data["channels"]} == {"n_z": "1", "p_dot": "rad/s^2", "q_dot": "rad/s^2", "r_dot": "rad/s^2"}
    req = data["requirements"]
    assert req["scales"]["p_dot"] == math.radians(1000.0) and req["maneuver"]["p_dot"] == math.radians(90.0)
    assert req["scales"]["n_z"] == 2.0 and req["scales"]["r_dot"] == math.radians(120.0)
    assert req["attitude"]["phi_deg"] == [-20.0, 20.0]  # angles keep their _deg keys
    # the results are in the same units: the binding maneuver corner is the maneuver box's corner in rad/s^2
    corner = data["exact"]["binding"]["maneuver_corner"]
    assert_allclose(np.abs(corner), [req["maneuver"][c] for c in data["channels"]], rtol=1e-15)


# ------------------------------------------------------------ progress of the commands
def test_commands_report_each_stage_on_a_non_terminal_stderr(tmp_path, capsys):
    assert main(["failures", "--executor", "serial", "--no-figures", "--out", str(tmp_path / "f")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "alloc: failure cases: 8 cases, started"
    assert err[1].startswith("alloc: failure cases: done, 8 cases in ") and len(err) == 2
    assert main(["verify", "--directions", "40", "--methods", "hrep", "scipy", "--single-calls", "5", "--no-figures",
                 "--out", str(tmp_path / "v")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "alloc: LP solves: 80 LPs, started" and err[1].startswith("alloc: LP solves: done, 80 LPs in ")


def test_quiet_commands_report_no_progress(tmp_path, capsys):
    assert main(["failures", "--executor", "serial", "--no-figures", "--quiet", "--out", str(tmp_path / "f")]) == 0
    assert main(["verify", "--directions", "20", "--methods", "hrep", "--single-calls", "5", "--no-figures", "--quiet",
                 "--out", str(tmp_path / "v")]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""


def test_scale_json_states_what_lambda_is(tmp_path):
    d = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    rows = tmp_path / "d.json"
    rows.write_text(json.dumps({"directions": d.tolist()}))
    out = tmp_path / "lam.json"
    assert main(["scale", "--set", "rotor8", "--directions", str(rows), "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["convention"].startswith("scale: the largest λ >= 0 with origin + λ d in the set")
    assert_allclose(data["scale"], boundary_scale(ROTOR8, d), rtol=1e-15)
    assert data["status"] == ["optimal", "optimal"] and data["set"] == "rotor8"


def test_rms_refuses_a_scheduler_without_a_study(tmp_path, capsys):
    from alloc.cli import main

    assert main(["rms", "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("alloc: error: --scheduler applies to --study") and err.count("\n") == 1
    assert not (tmp_path / "r").exists()


def test_running_out_of_memory_is_one_line_and_status_2(tmp_path, capsys, monkeypatch):
    from alloc.cli import main
    from alloc.cli import verify as command

    def exhausted(args):
        raise MemoryError

    monkeypatch.setattr(command, "run", exhausted)
    assert main(["verify", "--out", str(tmp_path / "v")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("alloc: error: the run needs more memory") and err.count("\n") == 1


@pytest.mark.parametrize("command, key, runs", [("scale", "directions", "hrep"), ("allocate", "demands", "hrep")])
def test_method_auto_is_the_default_and_the_output_names_what_ran(command, key, runs, tmp_path, monkeypatch):
    """``--method auto`` exists where the API has it and is the default: the closed form where the set's facets fit
    in memory, ``lp:highs`` where they do not (ALLOC_FACET_MEMORY_LIMIT); the JSON names the method that ran."""
    rows = tmp_path / "rows.json"
    rows.write_text(json.dumps({key: [[0.1, 0.2, 0.3], [0.0, 0.0, 1.0]]}))
    outs = {}
    for name, argv in (("default", []), ("auto", ["--method", "auto"]), ("explicit", ["--method", runs])):
        out = tmp_path / f"{name}.json"
        assert main([command, "--set", "rotor8", f"--{key}", str(rows), "--out", str(out), *argv]) == 0
        outs[name] = json.loads(out.read_text())
    assert outs["default"]["method"] == outs["auto"]["method"] == runs
    assert outs["default"]["scale"] == outs["explicit"]["scale"]
    monkeypatch.setenv("ALLOC_FACET_MEMORY_LIMIT", "1")
    out = tmp_path / "lp.json"
    assert main([command, "--set", "rotor8", f"--{key}", str(rows), "--out", str(out)]) == 0
    lp = json.loads(out.read_text())
    assert lp["method"] == "lp:highs"
    assert_allclose(np.array(lp["scale"], float), np.array(outs["default"]["scale"], float), rtol=1e-9)


def test_an_infinite_value_is_null_with_its_path_and_sign_never_a_string(tmp_path):
    """Before: a 1e-310 demand wrote "scale": ["inf", ...] (the docs promise no strings for numbers)."""
    from alloc.cli._writers import dumps

    demands = tmp_path / "tiny.json"
    demands.write_text(json.dumps({"demands": [[1e-310, 0.0, 0.0], [0.1, 0.0, 0.0]]}))
    out = tmp_path / "u.json"
    assert main(["allocate", "--set", "rotor8", "--demands", str(demands), "--out", str(out)]) == 0
    text = out.read_text()
    assert '"inf"' not in text and "Infinity" not in text
    data = json.loads(text)
    assert data["scale"][0] is None and data["scale"][1] > 1
    assert data["non_finite"]["scale[0]"] == "+inf" and set(data["non_finite"]) == {"note", "scale[0]"}
    written = json.loads(dumps({"a": [1.0, float("-inf"), float("nan")], "b": {"c": float("inf")}, "d": 2}))
    assert written["a"] == [1.0, None, None] and written["b"] == {"c": None} and written["d"] == 2
    assert {k: v for k, v in written["non_finite"].items() if k != "note"} == {"a[1]": "-inf", "b.c": "+inf"}
    assert "non_finite" not in json.loads(dumps({"a": [1.0, float("nan")]}))  # NaN: null, as documented, no entry
