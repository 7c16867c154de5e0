"""The documentation in docs/ stays true: its commands parse, its errors are the ones alloc prints,
its example files load, its Python snippets run, its links resolve; the licence and citation files match the package."""

from __future__ import annotations

import math
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

import alloc
from alloc.cli import COMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))

#: The two input files the examples of docs/commands.md are run with (as its first block makes them).
DIRS_CSV = "n_z,p_dot,r_dot\n1,0,0\n-1,0,0\n0,1,0\n0,0,1\n"
DEMANDS_JSON = '{"demands": [[0.2, 5.0, 0.5], [0.0, 0.0, 10.0]]}\n'


def blocks(page: Path, language: str) -> list[str]:
    """The fenced code blocks of one language (```language) of a page, in order."""
    return re.findall(rf"^```{language}\n(.*?)^```", page.read_text(encoding="utf-8"), re.MULTILINE | re.DOTALL)


def block_with(page: Path, language: str, marker: str) -> str:
    found = [b for b in blocks(page, language) if marker in b]
    assert len(found) == 1, f"{page.name}: expected one ```{language} block containing {marker!r}, found {len(found)}"
    return found[0]


def quoted_commands() -> list[tuple[str, str]]:
    """Every ``alloc ...`` line of a ```bash block in docs/, with its page."""
    out = []
    for page in PAGES:
        for block in blocks(page, "bash"):
            out += [(page.name, line.strip()) for line in block.splitlines() if line.strip().startswith("alloc ")]
    return out


def test_the_pages_exist_and_the_index_links_them():
    names = {p.name for p in PAGES}
    assert {"index.md", "conventions.md", "plant-format.md", "requirements-format.md", "file-formats.md", "commands.md"} <= names
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    for name in names - {"index.md"}:
        assert f"]({name})" in index, f"docs/index.md does not link {name}"


def test_every_command_has_a_section():
    text = (DOCS / "commands.md").read_text(encoding="utf-8")
    for name in COMMANDS:
        heading = "## alloc aero build" if name == "aero" else f"## alloc {name}"
        assert re.search(rf"^{re.escape(heading)}$", text, re.MULTILINE), f"docs/commands.md has no section '{heading}'"


@pytest.mark.parametrize(("page", "line"), quoted_commands(), ids=lambda x: x if isinstance(x, str) and x.startswith("alloc") else None)
def test_quoted_command_parses(page, line):
    """Each command line quoted in the docs is accepted by the parser of this version (options and values)."""
    argv = shlex.split(line)[1:]
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        assert exc.code == 0, f"{page}: '{line}' does not parse (exit {exc.code})"
        return
    assert args.command == argv[0]


def test_some_commands_are_quoted_from_every_section():
    """Each command of docs/commands.md is quoted at least once as it is run."""
    quoted = {shlex.split(line)[1] for page, line in quoted_commands() if page == "commands.md"}
    assert set(COMMANDS) <= quoted, f"not quoted: {sorted(set(COMMANDS) - quoted)}"


def _error_examples() -> list[tuple[str, str]]:
    """``$ alloc ...`` lines of docs/commands.md with the ``alloc: error: ...`` line printed after each."""
    text = (DOCS / "commands.md").read_text(encoding="utf-8")
    return re.findall(r"^\$ (alloc .*)\n(alloc: error: .*)$", text, re.MULTILINE)


@pytest.mark.parametrize(("line", "message"), _error_examples())
def test_documented_errors_are_the_ones_printed(line, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dirs.csv").write_text(DIRS_CSV)
    assert main(shlex.split(line)[1:]) == 2
    assert capsys.readouterr().err.strip() == message


def test_error_examples_exist():
    assert len(_error_examples()) >= 3


def test_alloc_scale_prints_the_documented_numbers(tmp_path, monkeypatch, capsys):
    """``alloc scale --set rotor8 --directions dirs.csv`` prints the λ that docs/commands.md shows (to 1e-12)."""
    text = (DOCS / "commands.md").read_text(encoding="utf-8")
    shown = re.search(r"```\nscale,status\n(.*?)```", text, re.DOTALL).group(1).split()
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dirs.csv").write_text(DIRS_CSV)
    assert main(["scale", "--set", "rotor8", "--directions", "dirs.csv"]) == 0
    printed = capsys.readouterr().out.split()[1:]
    np.testing.assert_allclose([float(r.split(",")[0]) for r in printed], [float(r.split(",")[0]) for r in shown], rtol=1e-12)
    assert [r.split(",")[1] for r in printed] == [r.split(",")[1] for r in shown]


def _write_doc_files(folder: Path) -> None:
    """The example files the docs name: my_plant.toml, my_requirements.toml, dirs.csv, demands.json."""
    plant = DOCS / "plant-format.md"
    (folder / "my_plant.toml").write_text(block_with(plant, "toml", "plant-file example: minimal"))
    (folder / "my_requirements.toml").write_text(block_with(DOCS / "requirements-format.md", "toml", "requirements-file example"))
    (folder / "dirs.csv").write_text(DIRS_CSV)
    (folder / "demands.json").write_text(DEMANDS_JSON)


def test_plant_examples_load(tmp_path):
    from alloc.aircraft import hover_ams, load_plant

    page = DOCS / "plant-format.md"
    minimal = block_with(page, "toml", "plant-file example: minimal")
    optional = block_with(page, "toml", "plant-file example: optional tables")
    (tmp_path / "minimal.toml").write_text(minimal)
    (tmp_path / "full.toml").write_text(minimal + optional)
    plant = load_plant(tmp_path / "minimal.toml")
    assert plant.n_rotors == 4 and plant.aero is None and plant.uncertainty == {}
    np.testing.assert_allclose(plant.inertia_kg_m2[0, 2], 0.001)  # -Ixz with xz = -0.001
    np.testing.assert_allclose(plant.tilts_rad, np.radians([0.0, 0.0, 0.0, 5.0]))
    full = load_plant(tmp_path / "full.toml")
    assert full.aero is not None and len(full.aero.booms) == 1
    assert full.aero.vertical_tail.chord_m == pytest.approx(0.03 / 0.15)  # the documented default area / span
    assert sorted(full.uncertainty) == ["cg_offset_m", "mass_kg", "thrust_coefficient"]
    assert hover_ams(full, channels=("n_z", "p_dot", "r_dot")).k == 3


def test_requirements_example_loads(tmp_path):
    from alloc.controllability.requirements import load_requirements

    path = tmp_path / "my_requirements.toml"
    path.write_text(block_with(DOCS / "requirements-format.md", "toml", "requirements-file example"))
    req = load_requirements(path)
    assert req.channels == ("n_z", "p_dot", "r_dot") and req.envelope == "ellipsoid" and req.beta_counts == (12, 24)
    assert req.maneuver["r_dot"] == pytest.approx(math.radians(20.0), rel=1e-15)
    assert req.maneuver["p_dot"] == pytest.approx(math.radians(90.0), rel=1e-15)  # a default kept beside the file's r_dot
    assert (req.n_phi, req.n_theta) == (5, 5)


def test_file_format_examples_load(tmp_path):
    from alloc.runtime.files import load_rows, load_set

    page = DOCS / "file-formats.md"
    set_text = block_with(page, "json", "set-file example")
    (tmp_path / "set.json").write_text(set_text)
    ams = load_set(tmp_path / "set.json")
    assert (ams.k, ams.m) == (3, 4)
    (tmp_path / "d.csv").write_text(next(b for b in blocks(page, "csv") if "u_min" not in b))  # not the CSV set file
    np.testing.assert_array_equal(load_rows(tmp_path / "d.csv", what="directions", key="directions"),
                                  [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, 0, 1]])
    (tmp_path / "dem.json").write_text(block_with(page, "json", '"demands"'))
    assert load_rows(tmp_path / "dem.json", what="demands", key="demands").shape == (2, 3)


@pytest.mark.parametrize("page", ["index.md", "plant-format.md", "requirements-format.md"])
def test_python_snippets_run(page, tmp_path, monkeypatch):
    """Every ```python block of these pages runs as written (in a folder holding the files the docs name)."""
    monkeypatch.chdir(tmp_path)
    _write_doc_files(tmp_path)
    snippets = blocks(DOCS / page, "python")
    assert snippets
    for code in snippets:
        exec(compile(code, f"docs/{page}", "exec"), {})  # noqa: S102 - the docs' own code


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def test_links_between_pages_resolve():
    anchors = {p.name: {_slug(h) for h in re.findall(r"^#+ (.*)$", p.read_text(encoding="utf-8"), re.MULTILINE)} for p in PAGES}
    for page in PAGES:
        for target, anchor in re.findall(r"\]\(([\w\-]+\.md)?(?:#([\w\-]+))?\)", page.read_text(encoding="utf-8")):
            name = target or page.name
            assert name in anchors, f"{page.name} links to a missing page {name}"
            if anchor:
                assert anchor in anchors[name], f"{page.name} links to a missing anchor {name}#{anchor}"


def test_licence_citation_and_typing_marker():
    licence = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert licence.startswith("MIT License") and "Copyright (c) 2026 the alloc developers" in licence
    cff = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert re.search(r"^cff-version: 1\.2\.0$", cff, re.MULTILINE)
    assert re.search(rf"^version: {re.escape(alloc.__version__)}$", cff, re.MULTILINE), "CITATION.cff version != alloc.__version__"
    assert re.search(r"^license: MIT$", cff, re.MULTILINE)
    for doi in ("10.3390/app11083685", "10.3390/app11083456"):
        assert f"doi: {doi}" in cff
    assert (ROOT / "alloc" / "py.typed").is_file()
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "## [Unreleased]" in changelog and f"## [{alloc.__version__}]" in changelog


# ----------------------------------------------------------------------------- behaviours the docs state
def _commands_text() -> str:
    return (DOCS / "commands.md").read_text(encoding="utf-8")


def _plain_block_after(text: str, marker: str) -> str:
    """The first unlabelled ``` block that starts right after the first ``` block containing ``marker``."""
    i = text.index(marker)
    rest = text[text.index("```\n", i) + 4:]  # past the end of the block holding the marker
    match = re.search(r"^```\n(.*?)^```", rest, re.MULTILINE | re.DOTALL)
    assert match, f"no output block after {marker!r}"
    return match.group(1)


def _close(printed: object, shown: object, where: str = "") -> None:
    """Equal JSON values: the same keys in the same order, strings and flags exact, numbers to 1e-12."""
    if isinstance(shown, dict):
        assert isinstance(printed, dict) and list(printed) == list(shown), f"{where}: keys {list(printed)} != {list(shown)}"
        for key in shown:
            _close(printed[key], shown[key], f"{where}.{key}")
    elif isinstance(shown, list):
        assert isinstance(printed, list) and len(printed) == len(shown), where
        for i, (a, b) in enumerate(zip(printed, shown)):
            _close(a, b, f"{where}[{i}]")
    elif isinstance(shown, float):
        assert printed == pytest.approx(shown, rel=1e-12, abs=1e-13), where
    else:
        assert printed == shown, f"{where}: {printed!r} != {shown!r}"


def test_allocate_prints_the_documented_json(tmp_path, monkeypatch, capsys):
    """``alloc allocate`` prints the JSON docs/commands.md shows: its fields, statuses optimal/scaled, absolute moments."""
    import json

    shown = json.loads(block_with(DOCS / "commands.md", "json", '"convention"'))
    monkeypatch.chdir(tmp_path)
    (tmp_path / "demands.json").write_text(DEMANDS_JSON)
    assert main(["allocate", "--set", "rotor8", "--demands", "demands.json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    # where the set file lies and which machine ran are this run's own; the file's hash is the set's
    assert printed["set_file"]["file_sha256"] == shown["set_file"]["file_sha256"] and printed["set_file"]["builtin"] == "rotor8"
    assert Path(printed["set_file"]["file"]).name == "rotor8.json"
    assert set(printed["provenance"]) == set(shown["provenance"])
    for key in ("set_file", "provenance"):
        printed[key] = shown[key]
    _close(printed, shown, "allocate")
    assert printed["status"] == ["optimal", "scaled"] and printed["scale"][0] >= 1.0 > printed["scale"][1]
    np.testing.assert_allclose(np.array(printed["demand"]) - printed["origin"], json.loads(DEMANDS_JSON)["demands"], atol=1e-15)
    # the documented columns and fields of file-formats.md name every key written
    row = next(line for line in (DOCS / "file-formats.md").read_text(encoding="utf-8").splitlines() if line.startswith("| `allocate` |"))
    assert set(printed) <= set(re.findall(r"`(\w+)`", row)), sorted(set(printed) - set(re.findall(r"`(\w+)`", row)))


def test_allocate_csv_outputs_are_the_documented_ones(tmp_path, monkeypatch):
    """The two CSV outputs of docs/commands.md, including the zero demand's empty scale, are what the quoted commands write."""
    text = _commands_text()
    monkeypatch.chdir(tmp_path)
    (tmp_path / "demands.json").write_text(DEMANDS_JSON)
    zero = re.search(r"^echo '(.*)' > zero\.json$", text, re.MULTILINE).group(1)
    (tmp_path / "zero.json").write_text(zero + "\n")
    for command in ("alloc allocate --set rotor8 --demands demands.json --out alloc.csv",
                    "alloc allocate --set rotor8 --demands zero.json --out zero.csv"):
        assert command in [line for _, line in quoted_commands()]
        assert main(shlex.split(command)[1:]) == 0
        shown = _plain_block_after(text, command).splitlines()
        written = (tmp_path / shlex.split(command)[-1]).read_text().splitlines()
        assert written[0] == shown[0]
        for got, want in zip(written[1:], shown[1:], strict=True):
            got, want = got.split(","), want.split(",")
            assert [c for c in got if not _is_number(c)] == [c for c in want if not _is_number(c)]
            np.testing.assert_allclose([float(c) for c in got if _is_number(c)], [float(c) for c in want if _is_number(c)],
                                       rtol=1e-12, atol=1e-13)
    assert ",,1.0,0.0,0.0,optimal," in (tmp_path / "zero.csv").read_text()  # a zero demand: no λ (an empty cell), not "inf"


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def test_exit_status_table_lists_every_status():
    text = _commands_text()
    table = text[text.index("## Exit status"):text.index("```", text.index("## Exit status"))]
    assert [int(s) for s in re.findall(r"^\| (\d+) \|", table, re.MULTILINE)] == [0, 1, 2, 130]
    assert "alloc optimize" in table and "alloc verify" in table and "alloc trim" in table  # the three sources of status 1


def test_optimize_without_a_feasible_design(tmp_path, monkeypatch, capsys):
    """The documented quad4 run: exit 1, the table and stderr line shown, null with its reason, every JSON key documented."""
    import json

    text = _commands_text()
    command = next(line for _, line in quoted_commands() if line.startswith("alloc optimize --plant quad4"))
    monkeypatch.chdir(tmp_path)
    assert main(shlex.split(command)[1:]) == 1
    out, err = capsys.readouterr()
    shown = _plain_block_after(text, command)
    def keep(s):
        return [line for line in s.splitlines() if not line.startswith("seconds: ")]  # timings vary
    assert keep(out) == keep(shown)
    reason_line = _plain_block_after(text, shown.splitlines()[-1]).strip()
    assert err.strip().splitlines()[-1] == reason_line
    data = json.loads((tmp_path / "optimize-quad4" / "optimize.json").read_text())
    assert data["feasible"] is False and data["single"] is None and data["initial"]["feasible"] is False
    assert reason_line == f"alloc optimize: single: {data['infeasible']['single']}"
    assert data["requirements"]["scales"]["p_dot"] == pytest.approx(math.radians(1000.0), rel=1e-15)  # SI, as documented
    row = next(line for line in (DOCS / "file-formats.md").read_text(encoding="utf-8").splitlines() if line.startswith("| `optimize.json` |"))
    documented = set(re.findall(r"`(\w+)`", row))
    written = set(data) | set(data["rms"]) | set(data["initial"]) | set(data["initial"]["unique"]) | set(data["timings"])
    assert written <= documented, sorted(written - documented)


def test_progress_lines_are_the_documented_ones():
    """The start and done lines docs/commands.md shows are the format of a stage off a terminal."""
    import io

    from alloc.runtime.progress import Stage

    text = _commands_text()
    start, done = re.findall(r"^(alloc: LP solves: .*)$", text, re.MULTILINE)[:2]
    ticks = iter([0.0, 5.28])
    buf = io.StringIO()
    with Stage("LP solves", 2500, unit="LP", mode="lines", stream=buf, clock=lambda: next(ticks)) as st:
        st.update(2500)
    assert buf.getvalue().splitlines() == [start, done]
    quiet = io.StringIO()
    with Stage("LP solves", 2500, unit="LP", quiet=True, stream=quiet) as st:
        st.update(2500)
    assert quiet.getvalue() == ""  # --quiet: nothing


def test_a_set_too_large_for_facets_is_as_documented(monkeypatch):
    """conventions.md: the 8 x 40 set has no facets, 'auto' runs lp:highs, and the facets' error is the one quoted."""
    from alloc.errors import SetTooLargeError

    monkeypatch.delenv("ALLOC_FACET_MEMORY_LIMIT", raising=False)
    text = (DOCS / "conventions.md").read_text(encoding="utf-8")
    message = re.search(r"^SetTooLargeError: (.*)$", text, re.MULTILINE).group(1)
    B = np.random.default_rng(0).standard_normal((8, 40))
    ams = alloc.AttainableMomentSet(B, -np.ones(40), np.ones(40))
    assert ams.facets_available is False and "not built (too many)" in repr(ams)
    assert alloc.solve_rays(ams, alloc.uniform_directions(2, 8, seed=0)).method == "lp:highs"
    with pytest.raises(SetTooLargeError) as exc:
        _ = ams.normals
    assert str(exc.value) == message
    small = alloc.AttainableMomentSet(B[:3], -np.ones(40), np.ones(40))
    assert small.facets_available and alloc.solve_rays(small, alloc.uniform_directions(2, 3, seed=0)).method == "hrep"


def test_the_documented_inertia_error(tmp_path, monkeypatch, capsys):
    """plant-format.md: the minimal example with xx = yy = 0.01 violates the triangle inequality, with the quoted message."""
    page = DOCS / "plant-format.md"
    message = re.search(r"^(alloc: error: plant file 'tri\.toml': .*triangle inequality.*)$", page.read_text(encoding="utf-8"),
                        re.MULTILINE).group(1)
    minimal = block_with(page, "toml", "plant-file example: minimal")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tri.toml").write_text(minimal.replace("xx = 0.02, yy = 0.02", "xx = 0.01, yy = 0.01"))
    assert main(["ams", "--plant", "tri.toml"]) == 2
    assert capsys.readouterr().err.strip() == message


def _readme_command_rows() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Commands\n"):text.index("## Python API\n")]
    return re.findall(r"^\| `(alloc [^`]*)` \|", section, re.MULTILINE)


def _subparser(name: str):
    import argparse

    def sub(parser):
        return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices

    words = name.split()
    parser = sub(build_parser())[words[0]]
    return sub(parser)[words[1]] if words[0] == "aero" else parser


def test_readme_command_rows_name_real_options():
    """Every command has a row in the README's Commands table, and every option a row names exists."""
    rows = _readme_command_rows()
    named = {" ".join(r.split()[1:3]) if r.split()[1] == "aero" else r.split()[1] for r in rows}
    assert {"aero build" if c == "aero" else c for c in COMMANDS} <= named
    for row in rows:
        name = " ".join(row.split()[1:3]) if row.split()[1] == "aero" else row.split()[1]
        known = set(_subparser(name)._option_string_actions)
        for option in re.findall(r"--[a-z][\w-]*", row):
            assert option in known, f"README row 'alloc {name}' names {option}, which alloc {name} does not take"
