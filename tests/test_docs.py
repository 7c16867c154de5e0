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
    (tmp_path / "d.csv").write_text(blocks(page, "csv")[0])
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
