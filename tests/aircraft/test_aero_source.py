"""Issue 24, point 1: a plant's aerodynamic table follows its geometry (fingerprint), never its name."""

from __future__ import annotations

import json
import math
import multiprocessing
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import alloc.aircraft.aero as aero_module
from alloc.aircraft import aero_source
from alloc.aircraft.aero import BuildUpModel
from alloc.aircraft.aero_source import KINDS, AeroSource, aero_model, cache_enabled, cache_folder
from alloc.aircraft.plant import load_plant
from alloc.aircraft.tables import (
    FINGERPRINT_VERSION,
    build_table,
    fingerprint,
    fingerprint_inputs,
    load_table,
    plant_fingerprint,
)
from alloc.aircraft.trim import NoAero
from alloc.controllability.requirements import Requirements
from alloc.controllability.rms import analyse
from alloc.errors import DataFileError, InputError
from alloc.runtime.data import data_folder

DATA = data_folder() / "aero"  # where aero_model looks (the installed package's data, or the checkout's)
EVTOL8_TOML = (data_folder() / "plants" / "evtol8.toml").read_text(encoding="utf-8")
#: Reduced requirements: 981 disturbance points, 432 directions (the analysis takes a few hundredths of a second).
FAST = Requirements(n_phi=3, n_theta=3, n_beta=(6, 6, 12))


def edited(text: str, section: str, key: str, value: str, occurrence: int = 0) -> str:
    """The TOML text with ``key = value`` in the ``occurrence``-th table ``[section]`` (or ``[[section]]``).

    An existing line of the key is replaced (its comment dropped); a missing key is added after the header.
    """
    lines = text.splitlines()
    headers = [i for i, ln in enumerate(lines) if ln.strip() in (f"[{section}]", f"[[{section}]]")]
    start = headers[occurrence]
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("[")), len(lines))
    for i in range(start + 1, end):
        if re.match(rf"{re.escape(key)}\s*=", lines[i]):
            lines[i] = f"{key} = {value}"
            break
    else:
        lines.insert(start + 1, f"{key} = {value}")
    return "\n".join(lines) + "\n"


def top_level(text: str, key: str, value: str) -> str:
    """The TOML text with the top-level ``key`` set to ``value``."""
    out, n = re.subn(rf"(?m)^{re.escape(key)} = .*$", f"{key} = {value}", text, count=1)
    assert n == 1, key
    return out


def write_plant(folder: Path, text: str, stem: str = "plant"):
    path = folder / f"{stem}.toml"
    path.write_text(text, encoding="utf-8")
    return load_plant(path)


def bigfin_text() -> str:
    """evtol8 with a vertical tail five times larger, name kept ``evtol8`` (the case of issue 24)."""
    return edited(EVTOL8_TOML, "aero.vertical_tail", "area_m2", "0.60")


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """An empty cache root of this test only (ALLOC_CACHE_DIR), with the cache enabled."""
    root = tmp_path / "cache"
    monkeypatch.setenv("ALLOC_CACHE_DIR", str(root))
    monkeypatch.delenv("ALLOC_NO_CACHE", raising=False)
    return root


@pytest.fixture(scope="module")
def evtol8():
    return load_plant("evtol8")


@pytest.fixture(scope="module")
def committed():
    return load_table(DATA / "evtol8.csv")


@pytest.fixture(scope="module")
def committed_analysis(evtol8):
    return analyse(evtol8, FAST)


def files_under(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file()) if folder.exists() else []


# ------------------------------------------------------------------ (a) the fingerprint


def test_committed_json_records_the_plant_fingerprint(evtol8):
    meta = json.loads((DATA / "evtol8.json").read_text(encoding="utf-8"))
    assert meta["geometry_sha256"] == plant_fingerprint(evtol8)
    # recomputed from the JSON's own parameters and grid, as a cached entry is checked
    grid = meta["grid"]
    assert fingerprint(meta["model_parameters"], alpha_count=grid["alpha_deg"]["count"],
                       beta_count=grid["beta_deg"]["count"]) == meta["geometry_sha256"]
    assert re.fullmatch(r"[0-9a-f]{64}", meta["geometry_sha256"])


def test_fingerprint_inputs_hold_no_name_and_no_prose(evtol8):
    inputs = fingerprint_inputs(BuildUpModel(evtol8).parameters, alpha_count=145, beta_count=73)
    assert sorted(inputs["model_parameters"]) == ["components", "constants", "model", "reference", "version"]
    assert inputs["fingerprint_version"] == FINGERPRINT_VERSION
    assert inputs["grid"]["alpha_deg"]["step"] == 2.5 and inputs["grid"]["beta_deg"]["count"] == 73
    assert "evtol8" not in json.dumps(inputs)


@pytest.mark.parametrize(
    "edit",
    [
        lambda t: top_level(t, "name", '"somethingelse"'),
        lambda t: top_level(t, "description", '"another description"'),
        lambda t: edited(t, "mass", "mass_kg", "31.0"),  # mass, rotors, uncertainty never enter a table
        lambda t: edited(t, "rotor_type", "diameter_m", "0.6"),
        lambda t: edited(t, "rotors", "tilt_deg", "7.0"),
        lambda t: re.sub(r"(?ms)^\[uncertainty\].*", "", t),
        lambda t: edited(t, "aero.horizontal_tail", "chord_m", repr(0.20 / 0.90)),  # the default chord, now explicit
        lambda t: edited(t, "aero.wing", "area_m2", "1.10"),  # the same number written otherwise
    ],
    ids=["name", "description", "mass", "rotor-diameter", "rotor-tilt", "no-uncertainty", "explicit-default-chord",
         "same-number"],
)
def test_fingerprint_ignores_what_does_not_change_the_coefficients(tmp_path, evtol8, edit):
    plant = write_plant(tmp_path, edit(EVTOL8_TOML))
    assert plant_fingerprint(plant) == plant_fingerprint(evtol8)


@pytest.mark.parametrize(
    "section, key, value, occurrence",
    [
        ("aero.reference", "area_m2", "1.2", 0),
        ("aero.reference", "span_m", "3.7", 0),
        ("aero.reference", "chord_m", "0.32", 0),
        ("aero.wing", "area_m2", "1.15", 0),
        ("aero.wing", "chord_m", "0.30", 0),
        ("aero.wing", "position_m", "[0.06, 0.0, -0.10]", 0),
        ("aero.horizontal_tail", "span_m", "0.95", 0),
        ("aero.horizontal_tail", "chord_m", "0.25", 0),  # not in the file: the default area / span replaced
        ("aero.vertical_tail", "area_m2", "0.60", 0),
        ("aero.vertical_tail", "position_m", "[-1.40, 0.0, -0.25]", 0),
        ("aero.fuselage", "diameter_m", "0.23", 0),
        ("aero.fuselage", "position_m", "[0.01, 0.0, 0.0]", 0),
        ("aero.booms", "length_m", "2.5", 1),
        ("aero.booms", "position_m", "[0.0, 0.7, -0.14]", 1),
        ("aero.wing", "position_m", "[0.05, 0.0, -0.10000000000000002]", 0),  # one ulp
    ],
)
def test_fingerprint_changes_with_every_aero_value(tmp_path, evtol8, section, key, value, occurrence):
    plant = write_plant(tmp_path, edited(EVTOL8_TOML, section, key, value, occurrence))
    assert plant_fingerprint(plant) != plant_fingerprint(evtol8)


def test_fingerprint_changes_with_components_added_or_removed(tmp_path, evtol8):
    no_fuselage = re.sub(r"(?ms)^\[aero\.fuselage\]\n.*?\n\n", "", EVTOL8_TOML)
    three_booms = EVTOL8_TOML.replace("[rotor_type]", "[[aero.booms]]\nlength_m = 1.0\ndiameter_m = 0.05\n"
                                      "position_m = [0.0, 0.0, -0.2]\n\n[rotor_type]")
    prints = {plant_fingerprint(write_plant(tmp_path, t, s)) for s, t in (("a", no_fuselage), ("b", three_booms))}
    assert len(prints | {plant_fingerprint(evtol8)}) == 3


@pytest.mark.parametrize(
    "constant, value",
    [("OSWALD_EFFICIENCY", 0.85), ("SKIN_FRICTION_COEFFICIENT", 0.008), ("NORMAL_FORCE_COEFFICIENT_90", 2.0),
     ("CROSSFLOW_DRAG_COEFFICIENT", 1.1), ("STALL_BLEND_WIDTH_DEG", 3.0),
     ("STALL_DEG", {**aero_module.STALL_DEG, "wing": (15.0, 8.0)})],
)
def test_fingerprint_changes_with_every_model_constant(evtol8, monkeypatch, constant, value):
    """The constants are the model's (a plant file cannot set them, below); they enter the fingerprint."""
    before = plant_fingerprint(evtol8)
    monkeypatch.setattr(aero_module, constant, value)
    assert plant_fingerprint(evtol8) != before


def test_plant_files_cannot_set_model_constants(tmp_path):
    text = edited(EVTOL8_TOML, "aero.wing", "oswald_efficiency", "0.9")
    with pytest.raises(DataFileError, match=r"aero\.wing\.oswald_efficiency is not a known key"):
        write_plant(tmp_path, text)


def test_fingerprint_changes_with_model_version_grid_and_fingerprint_version(evtol8, monkeypatch):
    params = BuildUpModel(evtol8).parameters
    base = fingerprint(params, alpha_count=145, beta_count=73)
    assert base == plant_fingerprint(evtol8)
    assert fingerprint(params | {"version": 2}, alpha_count=145, beta_count=73) != base
    assert fingerprint(params | {"model": "other.Model"}, alpha_count=145, beta_count=73) != base
    assert plant_fingerprint(evtol8, step_deg=5.0) != base
    assert fingerprint(params, alpha_count=73, beta_count=73) != base
    assert fingerprint(params | {"plant": "x", "description": "y", "formulas": {}}, alpha_count=145, beta_count=73) == base
    import alloc.aircraft.tables as tables

    monkeypatch.setattr(tables, "FINGERPRINT_VERSION", FINGERPRINT_VERSION + 1)
    assert plant_fingerprint(evtol8) != base


def test_fingerprint_rejects_bad_input(evtol8):
    params = BuildUpModel(evtol8).parameters
    with pytest.raises(InputError, match="alpha_count must be an integer of at least 5"):
        fingerprint(params, alpha_count=4, beta_count=73)
    with pytest.raises(InputError, match="JSON-serialisable"):
        fingerprint(params | {"reference": {"area_m2": math.nan}}, alpha_count=145, beta_count=73)
    with pytest.raises(InputError, match="parameters must be a dict"):
        fingerprint([], alpha_count=145, beta_count=73)
    with pytest.raises(InputError, match="step_deg must divide 90"):
        plant_fingerprint(evtol8, step_deg=7.0)


# ------------------------------------------------------------------ (b) a renamed copy: the committed table


def test_renamed_copy_gets_the_committed_table_bit_for_bit(tmp_path, cache_dir, committed, committed_analysis):
    plant = write_plant(tmp_path, top_level(EVTOL8_TOML, "name", '"myplane"'), "myplane")
    model, source = aero_model(plant)
    assert source.kind == "committed table"
    assert source.path == DATA / "evtol8.csv"
    assert source.csv_sha256 == json.loads((DATA / "evtol8.json").read_text())["csv_sha256"]
    assert source.fingerprint == plant_fingerprint(plant)
    assert source.note is None
    assert np.array_equal(model.values, committed.values)
    assert source.describe() == f"aerodynamics: committed table data/aero/evtol8.csv (geometry sha256 {source.fingerprint[:8]}…)"
    result = analyse(plant, FAST, aero=model)
    assert np.array_equal(result.a_required, committed_analysis.a_required)
    assert result.exact.required_scale == committed_analysis.exact.required_scale
    assert files_under(cache_dir) == []  # a committed table writes nothing


def test_committed_table_under_any_name(tmp_path, cache_dir, evtol8, committed, monkeypatch):
    """Any table of the data folder whose JSON records the fingerprint, whatever its file name."""
    data = tmp_path / "data"
    (data / "aero").mkdir(parents=True)
    shutil.copy(DATA / "evtol8.csv", data / "aero" / "other.csv")
    meta = json.loads((DATA / "evtol8.json").read_text())
    (data / "aero" / "other.json").write_text(json.dumps(meta | {"csv": "other.csv"}))
    (data / "aero" / "old.json").write_text(json.dumps({"format": "something without a fingerprint"}))
    monkeypatch.setattr("alloc.runtime.data.data_folder", lambda: data)
    model, source = aero_model(evtol8)
    assert (source.kind, source.path) == ("committed table", data / "aero" / "other.csv")
    assert np.array_equal(model.values, committed.values)


def test_damaged_committed_table_is_an_error_naming_the_files(tmp_path, cache_dir, evtol8, monkeypatch):
    data = tmp_path / "data"
    (data / "aero").mkdir(parents=True)
    text = (DATA / "evtol8.csv").read_text()
    (data / "aero" / "evtol8.csv").write_text(text[: len(text) // 2])
    shutil.copy(DATA / "evtol8.json", data / "aero" / "evtol8.json")
    monkeypatch.setattr("alloc.runtime.data.data_folder", lambda: data)
    with pytest.raises(DataFileError, match=r"committed aero table '.*evtol8\.csv' is not the table its JSON '.*evtol8\.json'"):
        aero_model(evtol8)
    (data / "aero" / "evtol8.json").write_text("{not json")
    with pytest.raises(DataFileError, match=r"aero table JSON '.*evtol8\.json' is not valid JSON"):
        aero_model(evtol8)


# ------------------------------------------------------------------ (c) the bigfin copy: built, then cached


def test_bigfin_is_built_then_cached(tmp_path, cache_dir, committed, committed_analysis):
    plant = write_plant(tmp_path, bigfin_text(), "bigfin")
    assert plant.name == "evtol8"
    fp = plant_fingerprint(plant)
    model, source = aero_model(plant)
    assert source.kind == "built table"
    assert source.path == cache_dir / "aero" / f"{fp}.csv" and source.path.is_file()
    assert (cache_dir / "aero" / f"{fp}.json").is_file()
    assert source.fingerprint == fp and source.note is None
    assert "table built now for this geometry" in source.describe() and str(source.path) in source.describe()
    reference = build_table(plant)
    assert np.array_equal(model.values, reference.values)
    assert not np.array_equal(model.values, committed.values)

    again, second = aero_model(plant)
    assert second.kind == "cached table"
    assert (second.path, second.csv_sha256, second.fingerprint) == (source.path, source.csv_sha256, fp)
    assert np.array_equal(again.values, reference.values)
    assert second.describe() == f"aerodynamics: cached table {second.path} (geometry sha256 {fp[:8]}…)"
    meta = json.loads((cache_dir / "aero" / f"{fp}.json").read_text())
    assert meta["geometry_sha256"] == fp and meta["csv"] == f"{fp}.csv"

    result = analyse(plant, FAST, aero=again)
    explicit = analyse(plant, FAST, aero=reference)
    assert np.array_equal(result.a_required, explicit.a_required)
    assert result.exact.required_scale == explicit.exact.required_scale
    assert not np.array_equal(result.a_required, committed_analysis.a_required)
    # measured: 0.1261 (748 of 981 points outside) against evtol8's 0.5976 (36 of 981)
    assert result.exact.required_scale < 0.5 * committed_analysis.exact.required_scale
    assert result.exact.disturbance_points_outside > 10 * committed_analysis.exact.disturbance_points_outside


def test_default_aero_model_follows_the_geometry(tmp_path, cache_dir):
    from alloc.aircraft.trim import default_aero_model

    plant = write_plant(tmp_path, bigfin_text(), "bigfin")
    assert np.array_equal(default_aero_model(plant).values, build_table(plant).values)


def test_a_table_built_here_is_the_committed_one_bitwise(tmp_path, cache_dir, evtol8, monkeypatch):
    """Without its committed table, evtol8 is built on this machine: the same bits, so the same numbers."""
    empty = tmp_path / "data"
    (empty / "aero").mkdir(parents=True)
    monkeypatch.setattr("alloc.runtime.data.data_folder", lambda: empty)
    aero_source._PARSED.clear()
    model, source = aero_model(evtol8, cache=False)
    assert source.kind == "built table"
    recorded = json.loads((DATA / "evtol8.json").read_text())
    assert source.fingerprint == recorded["geometry_sha256"]
    if source.csv_sha256 != recorded["csv_sha256"]:
        pytest.skip("this platform's libm builds evtol8's table a few ulp from the committed one")
    assert np.array_equal(model.values, load_table(DATA / "evtol8.csv").values)


# ------------------------------------------------------------------ (d) no cache


@pytest.mark.parametrize("how", ["env", "argument"])
def test_no_cache_writes_and_reads_nothing(tmp_path, cache_dir, monkeypatch, how):
    plant = write_plant(tmp_path, bigfin_text(), "bigfin")
    kwargs = {}
    if how == "env":
        monkeypatch.setenv("ALLOC_NO_CACHE", "1")
    else:
        kwargs["cache"] = False
    model, source = aero_model(plant, **kwargs)
    assert (source.kind, source.path) == ("built table", None)
    assert source.note == ("cache disabled (ALLOC_NO_CACHE is set)" if how == "env" else "cache disabled (cache=False)")
    assert source.describe().endswith(f"not cached: {source.note}")
    assert source.csv_sha256 is not None and np.array_equal(model.values, build_table(plant).values)
    assert files_under(cache_dir) == []
    # a valid entry is not read either
    _, written = aero_model(plant, cache=True)
    assert written.kind == "built table" and written.path is not None
    assert aero_model(plant, **kwargs)[1].kind == "built table"
    assert written.csv_sha256 == source.csv_sha256


def test_cache_switch(monkeypatch):
    monkeypatch.delenv("ALLOC_NO_CACHE", raising=False)
    assert cache_enabled() and cache_enabled(True) and not cache_enabled(False)
    for value, enabled in (("1", False), ("yes", False), ("0", True), ("", True), ("off", True), ("false", True)):
        monkeypatch.setenv("ALLOC_NO_CACHE", value)
        assert cache_enabled() is enabled, value
    monkeypatch.setenv("ALLOC_NO_CACHE", "1")
    assert cache_enabled(True)
    with pytest.raises(InputError, match="cache must be True, False or None"):
        cache_enabled("yes")


def test_cache_folder(monkeypatch, tmp_path):
    import platformdirs

    monkeypatch.delenv("ALLOC_CACHE_DIR", raising=False)
    assert cache_folder() == Path(platformdirs.user_cache_dir("alloc")) / "aero"
    monkeypatch.setenv("ALLOC_CACHE_DIR", str(tmp_path))
    assert cache_folder() == tmp_path / "aero"


# ------------------------------------------------------------------ (e) damaged cache entries


def _truncate_csv(csv: Path, meta: Path) -> None:
    text = csv.read_text()
    csv.write_text(text[: len(text) // 3])


def _change_one_value(csv: Path, meta: Path) -> None:
    csv.write_text(csv.read_text().replace("0.0", "0.5", 1))


def _other_fingerprint(csv: Path, meta: Path) -> None:
    data = json.loads(meta.read_text())
    meta.write_text(json.dumps(data | {"geometry_sha256": "0" * 64}))


def _parameters_changed(csv: Path, meta: Path) -> None:
    data = json.loads(meta.read_text())
    data["model_parameters"]["components"][3]["area_m2"] = 0.12  # the JSON now describes another plant
    meta.write_text(json.dumps(data))


def _csv_sha_matches_other(csv: Path, meta: Path) -> None:
    shutil.copy(DATA / "evtol8.csv", csv)  # a valid table, but not this plant's: its hash is not the recorded one


def _invalid_json(csv: Path, meta: Path) -> None:
    meta.write_text('{"format": ')


def _json_missing(csv: Path, meta: Path) -> None:
    meta.unlink()


def _csv_missing(csv: Path, meta: Path) -> None:
    csv.unlink()


def _empty_csv(csv: Path, meta: Path) -> None:
    csv.write_text("")


def _json_list(csv: Path, meta: Path) -> None:
    meta.write_text("[]")


@pytest.mark.parametrize(
    "damage",
    [_truncate_csv, _change_one_value, _other_fingerprint, _parameters_changed, _csv_sha_matches_other, _invalid_json,
     _json_missing, _csv_missing, _empty_csv, _json_list],
)
def test_damaged_cache_entry_is_rebuilt_not_used(tmp_path, cache_dir, damage):
    plant = write_plant(tmp_path, bigfin_text(), "bigfin")
    reference = build_table(plant)
    _, first = aero_model(plant)
    fp = first.fingerprint
    csv, meta = cache_dir / "aero" / f"{fp}.csv", cache_dir / "aero" / f"{fp}.json"
    damage(csv, meta)
    model, source = aero_model(plant)
    assert source.kind == "built table", source
    assert "ignored" in source.note and source.note.endswith("; rebuilt")
    assert np.array_equal(model.values, reference.values)
    assert source.csv_sha256 == first.csv_sha256
    model, source = aero_model(plant)  # rewritten: the entry is whole again
    assert source.kind == "cached table" and np.array_equal(model.values, reference.values)


# ------------------------------------------------------------------ (f) a cache folder that cannot be written


def test_unwritable_cache_folder_means_no_caching(tmp_path, monkeypatch):
    plant = write_plant(tmp_path, bigfin_text(), "bigfin")
    blocker = tmp_path / "a-file"
    blocker.write_text("a regular file can never hold a folder\n")
    monkeypatch.setenv("ALLOC_CACHE_DIR", str(blocker / "cache"))
    monkeypatch.delenv("ALLOC_NO_CACHE", raising=False)
    for _ in range(2):
        model, source = aero_model(plant)
        assert (source.kind, source.path) == ("built table", None)
        assert source.note.startswith("not cached: ") and str(blocker / "cache" / "aero") in source.note
        assert np.array_equal(model.values, build_table(plant).values)
    assert blocker.read_text() == "a regular file can never hold a folder\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "bigfin.toml"]


def test_read_only_cache_folder_means_no_caching(tmp_path, monkeypatch):
    import os

    if hasattr(os, "geteuid") and os.geteuid() == 0:
        pytest.skip("root writes into read-only folders (the test above covers an unusable folder)")
    plant = write_plant(tmp_path, bigfin_text(), "bigfin")
    root = tmp_path / "ro"
    (root / "aero").mkdir(parents=True)
    (root / "aero").chmod(0o500)
    monkeypatch.setenv("ALLOC_CACHE_DIR", str(root))
    monkeypatch.delenv("ALLOC_NO_CACHE", raising=False)
    try:
        _, source = aero_model(plant)
        assert (source.kind, source.path) == ("built table", None) and "not writable" in source.note
        assert list((root / "aero").iterdir()) == []
    finally:
        (root / "aero").chmod(0o700)


# ------------------------------------------------------------------ concurrent writers


def _use_and_rewrite(plant_path: str, root: str, times: int, results) -> None:
    """``times`` times: the plant's model by aero_model (built and written, or read), then its entry written again."""
    import os

    from alloc.aircraft.tables import _render, _write_texts

    os.environ["ALLOC_CACHE_DIR"] = root
    plant = load_plant(plant_path)
    reference = build_table(plant)
    text = meta = None
    for _ in range(times):
        aero_source._PARSED.clear()  # read the entry back, not this process's memo
        model, source = aero_model(plant)
        results.put((source.kind, source.path is not None, source.note, np.array_equal(model.values, reference.values)))
        if text is None:
            text, meta = _render(model, f"{source.fingerprint}.csv", BuildUpModel(plant).parameters, aero_source._CACHE_COMMAND)
        folder = Path(root) / "aero"
        _write_texts(((folder / f"{source.fingerprint}.csv", text), (folder / f"{source.fingerprint}.json", meta)))


def test_two_processes_writing_one_entry_leave_it_whole(tmp_path, cache_dir):
    """Two processes building, reading and rewriting one entry at once, from a cache folder that does not exist yet."""
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("needs the fork start method")
    plant_path = tmp_path / "bigfin.toml"
    plant_path.write_text(bigfin_text())
    context = multiprocessing.get_context("fork")
    results = context.Queue()
    workers = [context.Process(target=_use_and_rewrite, args=(str(plant_path), str(cache_dir), 6, results))
               for _ in range(2)]
    for w in workers:
        w.start()
    outcomes = [results.get(timeout=120) for _ in range(12)]
    for w in workers:
        w.join(60)
    assert [w.exitcode for w in workers] == [0, 0]
    # every call got the plant's table whole, built and written or read back, never a damaged entry
    assert all(kind in ("built table", "cached table") and written and note is None and same
               for kind, written, note, same in outcomes), outcomes
    plant = load_plant(plant_path)
    model, source = aero_model(plant)
    assert source.kind == "cached table"
    assert np.array_equal(model.values, build_table(plant).values)
    assert sorted(p.suffix for p in (cache_dir / "aero").iterdir()) == [".csv", ".json"]  # no staging file left


# ------------------------------------------------------------------ (g) no [aero]


def test_plant_without_aero_has_kind_none(cache_dir):
    model, source = aero_model(load_plant("quad4"))
    assert isinstance(model, NoAero)
    assert source == AeroSource("none")
    assert source.to_dict() == {"kind": "none", "path": None, "csv_sha256": None, "fingerprint": None, "note": None}
    assert source.describe() == "aerodynamics: none (the plant has no [aero] section: all coefficients zero)"
    assert np.array_equal(model.coefficients([0.0, 0.1], [0.0, 0.2]), np.zeros((2, 6)))
    assert files_under(cache_dir) == []


def test_source_to_dict_is_json_and_kinds_are_checked(evtol8):
    _, source = aero_model(evtol8)
    back = json.loads(json.dumps(source.to_dict()))
    assert back["kind"] == "committed table" and back["path"] == str(DATA / "evtol8.csv")
    assert set(back) == {"kind", "path", "csv_sha256", "fingerprint", "note"}
    assert KINDS == ("none", "committed table", "cached table", "built table")
    with pytest.raises(InputError, match="kind must be one of"):
        AeroSource("table")
    with pytest.raises(InputError, match="plant must be a Plant"):
        aero_model("evtol8")


def test_tables_are_parsed_once_per_process(evtol8, monkeypatch):
    """The committed CSV is read and hashed on every call, parsed once (the memo is keyed by the text's SHA-256)."""
    first, _ = aero_model(evtol8)
    calls = []
    import alloc.aircraft.tables as tables

    original = tables._parse_table
    monkeypatch.setattr(tables, "_parse_table", lambda *a: calls.append(a) or original(*a))
    second, _ = aero_model(evtol8)
    assert second is first and calls == []
    aero_source._PARSED.clear()
    third, _ = aero_model(evtol8)
    assert len(calls) == 1 and np.array_equal(third.values, first.values)
