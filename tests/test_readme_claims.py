"""The README's numbers and promises that no other test checks, each checked as stated.

Every test names the README passage it backs (section, and the line of the
README at the time of writing).  Numbers printed in the README are parsed
from it where a table or an output block holds them, so a changed README
fails here until the code agrees.  Claims found false are written as strict
``xfail`` tests whose reason says what the README says and what the code does.

Not here (checked elsewhere or deliberately not at all): the benchmark timing
table and the ``alloc verify`` table (regenerated separately), and the
multi-variable columns of the option table's ``--failure-objective worst`` and
``--objective required_scale`` rows (their ``--mode both`` runs take 20-45 s).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import alloc
from alloc import AttainableMomentSet
from alloc.aircraft import hover_ams, load_plant
from alloc.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
EVTOL = load_plant("evtol8")


# ----------------------------------------------------------------------------- helpers
def section(start: str, end: str) -> str:
    """The README text from the heading ``start`` to the heading ``end``."""
    i = README.index(start)
    return README[i:README.index(end, i)]


def table_rows(text: str) -> list[list[str]]:
    """The cells of every Markdown table row of ``text`` (header and separator rows included)."""
    return [[c.strip() for c in line.strip().strip("|").split("|")] for line in text.splitlines() if line.startswith("|")]


def number(cell: str) -> float:
    """The first number of a README cell (thousands commas, the Unicode minus and ** bold removed)."""
    match = re.search(r"[-+]?\d[\d,]*\.?\d*(?:e[-+]?\d+)?", cell.replace("−", "-").replace("**", ""))
    assert match, f"no number in {cell!r}"
    return float(match.group(0).replace(",", ""))


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``alloc argv`` in this process: (status, stdout, stderr), whether main returns or argparse exits."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = int(exc.code)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def rms_evtol8():
    """The RMS analysis of evtol8 with the paper's requirements (what ``alloc rms`` runs)."""
    from alloc.controllability.rms import analyse

    return analyse(EVTOL)


# ============================================================================ Quick start and extras
def test_verify_defaults_are_the_quick_start_run():
    """README l. 17-19, 130: ``alloc verify`` runs 10,000 directions, seed 0, against lp:highs, on evtol8's
    hover AMS in (n_z, ṗ, ṙ) with the origin at hover; the header's set has k = 3, m = 8 and 56 facets."""
    from alloc.cli._common import set_from_args

    args = build_parser().parse_args(["verify"])
    assert (args.directions, args.seed, args.reference) == (10_000, 0, "lp:highs")
    ams, source = set_from_args(args)
    assert source == "plant evtol8 [n_z, p_dot, r_dot; origin at hover]"
    assert (ams.k, ams.m, ams.n_facets) == (3, 8, 56)
    assert_allclose(ams.origin, hover_ams(EVTOL, channels=("n_z", "p_dot", "r_dot")).origin, rtol=0, atol=0)
    assert ams.origin[0] == pytest.approx(1.0, rel=1e-15) and np.all(ams.origin[1:] == 0.0)


def test_the_test_extra_installs_solvers_and_fast():
    """README l. 31-37: ``test`` installs ``solvers`` (clarabel, cvxpy) and ``fast`` (numba); ``dist`` is Dask."""
    import tomllib

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert any(r.startswith("alloc[") and {"solvers", "fast"} <= set(r[6:r.index("]")].split(",")) for r in extras["test"])
    assert {r.split(">")[0] for r in extras["solvers"]} == {"clarabel", "cvxpy"}
    assert [r.split(">")[0] for r in extras["fast"]] == ["numba"]
    assert [r.split(">")[0] for r in extras["dist"]] == ["dask[distributed]"]


def test_auto_kernel_runs_numpy_for_a_small_first_call(monkeypatch):
    """README l. 33-36: with ``auto`` a call below 5·10⁷ scores runs numpy until the compiled module is
    loaded; a call at 5·10⁷ or after the module is loaded takes the compiled kernel; ALLOC_RAY_KERNEL=numpy forces numpy."""
    from alloc.geometry import kernels

    assert kernels.FIRST_LOAD_SCORES == 5 * 10**7
    monkeypatch.delenv(kernels.ENV_VAR, raising=False)
    monkeypatch.delitem(sys.modules, kernels._NUMBA_MODULE, raising=False)
    assert kernels.call_backend(5 * 10**7 - 1) == "numpy"
    assert kernels.call_backend(5 * 10**7) == kernels.kernel_backend()
    monkeypatch.setitem(sys.modules, kernels._NUMBA_MODULE, object())  # "loaded"
    assert kernels.call_backend(10) == kernels.kernel_backend()
    monkeypatch.setenv(kernels.ENV_VAR, "numpy")
    assert kernels.call_backend(10**9) == "numpy"


# ============================================================================ Commands
def test_scale_reads_npy_directions_and_writes_json_and_csv(tmp_path):
    """README l. 44: ``alloc scale`` takes .json/.csv/.npy directions and writes .json/.csv (λ to 1e-15 of hrep)."""
    d = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.5], [-0.3, 0.1, 1.0]])
    np.save(tmp_path / "d.npy", d)
    (tmp_path / "d.csv").write_text("\n".join(",".join(repr(float(v)) for v in row) for row in d) + "\n")
    (tmp_path / "d.json").write_text(json.dumps({"directions": d.tolist()}))
    from alloc.runtime.data import builtin_set_path
    from alloc.runtime.files import load_set

    expected = alloc.boundary_scale(load_set(builtin_set_path("rotor8")), d)
    for source in ("d.npy", "d.csv", "d.json"):
        for out in ("lam.json", "lam.csv"):
            code, _, err = run_cli(["scale", "--set", "rotor8", "--directions", str(tmp_path / source), "--out", str(tmp_path / out)])
            assert code == 0, err
        assert_allclose(json.loads((tmp_path / "lam.json").read_text())["scale"], expected, rtol=1e-15)
        rows = (tmp_path / "lam.csv").read_text().splitlines()
        assert rows[0] == "scale,status"
        assert_allclose([float(r.split(",")[0]) for r in rows[1:]], expected, rtol=1e-15)


def test_ams_prints_b_facets_extent_and_acai(tmp_path):
    """README l. 47: ``alloc ams`` prints B, the facets, the hover AMS extent along each channel and its ACAI."""
    from alloc.allocation import acai

    code, out, _ = run_cli(["ams"])
    assert code == 0
    ams = hover_ams(EVTOL)
    assert f"{ams.n_facets} facets" in out and "B per unit omega_max^2" in out
    for channel in ("n_z", "p_dot", "q_dot", "r_dot"):
        assert re.search(rf"^{channel}\s+\S+\s+\S+$", out, re.MULTILINE), channel
    assert f"ACAI (signed distance from hover to the boundary, channel units, unscaled): {acai(ams):+.6g}" in out


def test_failures_writes_json_csv_and_png(tmp_path):
    """README l. 52: ``alloc failures`` writes failures.json, failures.csv and failures.png; the CSV holds the JSON's cases."""
    out = tmp_path / "f"
    code, _, err = run_cli(["failures", "--executor", "serial", "--quiet", "--out", str(out)])
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["failures.csv", "failures.json", "failures.png"]
    cases = json.loads((out / "failures.json").read_text())["cases"]
    rows = (out / "failures.csv").read_text().splitlines()
    assert rows[0].startswith("case,") and [r.split(",")[0] for r in rows[1:]] == [c["case"] for c in cases]


# ============================================================================ exit status and output
def test_trim_exits_1_when_a_point_is_left_untrimmed():
    """README l. 56-57: exit 1 when ``trim`` left a point untrimmed (``--limits 60 60 40 --counts 2 2 2``: 4 of 8)."""
    code, out, err = run_cli(["trim", "--limits", "60", "60", "40", "--counts", "2", "2", "2"])
    assert code == 1
    status = [line.split(",")[-1] for line in out.splitlines()[1:]]
    assert len(status) == 8 and status.count("negative_thrust") == 4 and status.count("converged") == 4
    assert err.strip() == "alloc: 4 of 8 points did not trim (see the status column)"
    assert run_cli(["trim"])[0] == 0  # the default envelope trims everywhere


def test_interrupted_run_exits_130_and_leaves_nothing(tmp_path, monkeypatch):
    """README l. 58-60: 130 interrupted (Ctrl-C); a failed run leaves no file and no folder it made, earlier results stay."""

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("alloc.plots.plot_compare", interrupted)  # after the report is staged, before the commit
    fresh = tmp_path / "new" / "c"
    argv = ["compare", "--set", "admire", "--methods", "direct", "--demands", "50", "--directions", "20", "--quiet"]
    code, out, err = run_cli(argv + ["--out", str(fresh)])
    assert code == 130 and err == "alloc: interrupted; nothing was written\n" and out == ""
    assert not (tmp_path / "new").exists()
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / "compare.json").write_text("earlier")
    assert run_cli(argv + ["--out", str(earlier)])[0] == 130
    assert [p.name for p in earlier.iterdir()] == ["compare.json"] and (earlier / "compare.json").read_text() == "earlier"


#: Each report-writing command with a small run, the report it writes and its figures.
REPORTS = {
    "verify": (["verify", "--directions", "20", "--methods", "hrep", "--single-calls", "3"], "verify.json",
               ("verify_scale.png", "verify_time.png", "verify_error.png")),
    "compare": (["compare", "--set", "admire", "--methods", "pinv-clip", "direct", "--demands", "50", "--directions", "20"],
                "compare.json", ("compare.png",)),
    "rms": (["rms", "--n-attitude", "2", "2"], "rms.json", ("rms_sets.png",)),
    "rms-study": (["rms", "--study", "directions", "--channels", "n_z", "p_dot", "r_dot", "--n-beta", "4", "8",
                   "--n-attitude", "2", "2"], "rms_study_directions.json", ()),
    "failures": (["failures", "--executor", "serial"], "failures.json", ("failures.png",)),
    "uncertainty": (["uncertainty", "--samples", "2", "--executor", "serial"], "uncertainty.json", ("uncertainty.png",)),
    "optimize": (["optimize", "--mode", "single", "--n-beta", "6", "6", "12"], "optimize.json",
                 ("optimize_sweep.png", "optimize_sets.png", "optimize_cdf.png")),
}
ANALYSES = ("rms", "rms-study", "failures", "uncertainty", "optimize")


@pytest.fixture(scope="module")
def report_runs(tmp_path_factory):
    """Each command of REPORTS run once with --no-figures into a folder holding stale figures of an earlier run."""
    runs = {}
    for name, (argv, report, figures) in REPORTS.items():
        out = tmp_path_factory.mktemp(name)
        for fig in figures:
            (out / fig).write_bytes(b"from an earlier run")
        code, stdout, err = run_cli(argv + ["--no-figures", "--out", str(out)])
        assert code == 0, (name, err)
        runs[name] = (out, json.loads((out / report).read_text()), stdout)
    return runs


@pytest.mark.parametrize("name", sorted(REPORTS))
def test_every_report_json_carries_units_and_provenance(report_runs, name):
    """README l. 61-63: every report JSON carries a per-channel ``units`` field (verify.json under ``set.units``,
    as docs/file-formats.md says) and its ``provenance``; the analyses' also their requirements, in SI (rad/s²)."""
    _, data, _ = report_runs[name]
    units = data["set"]["units"] if name == "verify" else data["units"]
    three = ["n_z", "p_dot", "r_dot"] if name in ("verify", "rms-study") else ["n_z", "p_dot", "q_dot", "r_dot"]
    channels = data.get("channels", three)
    assert set(channels) <= set(units), (channels, units)
    from alloc.cli._common import CHANNEL_UNITS

    for c in channels:
        assert units[c] == CHANNEL_UNITS.get(c, units[c]), c
    assert {"alloc", "packages", "python", "timestamp", "command"} <= set(data["provenance"])
    if name in ANALYSES:
        req = data["requirements"]
        assert req["scales"]["p_dot"] == math.radians(1000.0) and req["maneuver"]["r_dot"] == math.radians(30.0)
        assert "deg/s" not in json.dumps(req)


@pytest.mark.parametrize("name", sorted(n for n in REPORTS if REPORTS[n][2]))
def test_no_figures_removes_the_earlier_runs_figures_and_says_so(report_runs, name):
    """README l. 60-61: a run removes its command's figures from an earlier run that it does not write, and says so."""
    out, _, stdout = report_runs[name]
    figures = REPORTS[name][2]
    assert not any((out / f).exists() for f in figures)
    line = next(line for line in stdout.splitlines() if line.startswith("removed "))
    assert all(str(out / f) in line for f in figures) and line.endswith("(from an earlier run; not written by this one)")


def test_optimize_reports_every_design_with_three_js_both_condition_numbers_and_both_scales(report_runs):
    """README l. 51: every design with J in three forms, both condition numbers and both scales; optimize.json has
    the table's columns, the sweep, ``feasible``/``infeasible``, ``definitions`` and seconds per stage."""
    _, data, _ = report_runs["optimize"]
    for name in ("initial", "single"):
        assert {"cost", "cost_mean", "cost_hull", "condition_number_scaled", "condition_number_force_moment",
                "required_scale", "disturbance_scale"} <= set(data[name]), name
    assert data["feasible"] is True and data["infeasible"] == {}
    assert len(data["sweep_deg"]) == len(data["sweep_cost"]) == 601 and {"cost", "cost_hull"} <= set(data["definitions"])
    assert {"rms", "sweep", "single"} <= set(data["seconds"])


# ============================================================================ Python API and conventions
def test_readme_set_runs_hrep_by_default_and_the_hover_set_is_omega_squared():
    """README l. 80, 86: ``method="auto"`` is hrep for the snippet's set; the hover AMS has u = ω² in [0, 650²]
    and its origin at hover (n_z = 1, no angular acceleration)."""
    B = np.random.default_rng(0).normal(size=(3, 8))
    ams = AttainableMomentSet(B, -np.ones(8), np.ones(8))
    assert alloc.solve_rays(ams, alloc.uniform_directions(10, 3, seed=1)).method == "hrep"
    hover = hover_ams(EVTOL, channels=("n_z", "p_dot", "r_dot"))
    assert np.all(hover.u_min == 0.0) and np.all(hover.u_max == 650.0**2)
    assert_allclose(hover.origin, [1.0, 0.0, 0.0], rtol=1e-15, atol=1e-15)


def test_lambda_is_in_units_of_the_direction_and_ends_on_the_boundary():
    """README l. 94-95: λ(d) is the largest λ >= 0 with origin + λ d in the set, in units of d's length:
    λ(c d) = λ(d) / c to 1e-15, and origin + λ d lies on the boundary (a facet tight to 1e-12 of the set's size)."""
    ams = hover_ams(EVTOL, channels=("n_z", "p_dot", "r_dot"))
    d = alloc.uniform_directions(50, 3, seed=3)
    lam = alloc.boundary_scale(ams, d)
    for c in (1e-3, 7.0, 1e4):
        assert_allclose(alloc.boundary_scale(ams, c * d), lam / c, rtol=1e-14)
    tight = ((lam[:, None] * d) @ ams.normals.T - ams.offsets).max(axis=1)
    assert np.all(np.abs(tight) <= 1e-12 * ams.size)


# ============================================================================ the LP methods
def test_every_highs_based_method_runs_with_feasibility_tolerance_1e9():
    """README l. 108: all HiGHS-based methods run with primal/dual feasibility tolerance 1e-9."""
    from alloc.rays.lp import make_lp_solver
    from alloc.rays.lp._common import HIGHS_FEASIBILITY_TOL
    from alloc.rays.lp.cvxpy_backend import CvxpyHighsRaySolver

    assert HIGHS_FEASIBILITY_TOL == 1e-9
    ams = AttainableMomentSet(np.random.default_rng(0).normal(size=(3, 6)), -np.ones(6), np.ones(6))
    h = make_lp_solver("lp:highs", ams)._h
    for option in ("primal_feasibility_tolerance", "dual_feasibility_tolerance"):
        value = h.getOptionValue(option)
        assert (value[-1] if isinstance(value, tuple) else value) == 1e-9, option
        assert CvxpyHighsRaySolver.solver_options[option] == 1e-9
        assert make_lp_solver("scipy", ams)._options[option] == 1e-9


def test_every_method_including_clarabel_is_held_to_1e9():
    """README l. 115-116: Clarabel, an interior-point solver, is held to 1e-9 like the others (the harness's tolerance)."""
    from alloc.rays.methods import METHODS
    from alloc.rays.verify import default_tolerance

    assert {name: default_tolerance(name) for name in METHODS} == dict.fromkeys(METHODS, 1e-9)
    B = np.random.default_rng(10).normal(size=(3, 8))
    ams = AttainableMomentSet(B, -np.ones(8), np.ones(8))
    d = alloc.uniform_directions(200, 3, seed=4)
    res = alloc.solve_rays(ams, d, method="lp:clarabel")
    assert np.all(res.status == "optimal")
    assert_allclose(res.scale, alloc.boundary_scale(ams, d), rtol=1e-9, atol=0)


def test_lp_models_are_built_once_and_updated_per_direction():
    """README l. 103-105: lp:highs is one persistent highspy model, lp:clarabel one persistent Clarabel solver with
    its data updated per direction, the cvxpy methods one DPP problem with the direction a parameter, compiled once."""
    pytest.importorskip("cvxpy")
    from alloc.rays.lp import make_lp_solver

    ams = AttainableMomentSet(np.random.default_rng(0).normal(size=(3, 6)), -np.ones(6), np.ones(6))
    d = alloc.uniform_directions(3, 3, seed=0)
    expected = alloc.boundary_scale(ams, d)
    for method, attribute in (("lp:highs", "_h"), ("lp:clarabel", "_solver"), ("cvxpy:HIGHS", "_prob"), ("cvxpy:CLARABEL", "_prob")):
        solver = make_lp_solver(method, ams)
        model = getattr(solver, attribute)
        scales, compiled = [], []
        for row in d:
            scales.append(solver.solve(row).scale)
            assert getattr(solver, attribute) is model, method
            if attribute == "_prob":
                compiled.append(model._cache.param_prog)
        assert_allclose(scales, expected, rtol=1e-9, err_msg=method)
        if attribute == "_prob":
            assert model.is_dpp() and len(model.parameters()) == 1 and model.parameters()[0] is solver._d
            assert compiled[0] is not None and all(c is compiled[0] for c in compiled), method
        if method == "lp:clarabel":
            assert model.is_data_update_allowed()


def _lp_methods() -> list[str]:
    from alloc.rays.lp import available_lp_methods

    return list(available_lp_methods())


@pytest.mark.parametrize("method", _lp_methods())
def test_a_solver_answer_short_of_the_proved_vertex_counts_within_1e6_only(method, monkeypatch):
    """README l. 111-114: when the duals do not prove the solver's λ (here it stops short of the optimum),
    the vertex they name is computed and reported, provided the solver's answer lies within 1e-6 of it
    (scaled units, 1e-6 (1 + t)); 2e-6 off is ``check_failed``."""
    from alloc.rays.lp import make_lp_solver
    from alloc.rays.lp._common import SOLVER_TOL, RawAnswer

    assert SOLVER_TOL == 1e-6
    B = np.random.default_rng(10).normal(size=(3, 8))
    ams = AttainableMomentSet(B, -np.ones(8), np.ones(8))  # origin at the centre: scaled c = 0
    d = alloc.uniform_directions(4, 3, seed=2)
    exact = alloc.boundary_scale(ams, d)
    for fraction, status in ((0.5, "optimal"), (2.0, "check_failed")):
        solver = make_lp_solver(method, ams)
        run = solver._run

        def short(d_hat, run=run, fraction=fraction):
            raw = run(d_hat)
            t = raw.t - fraction * SOLVER_TOL * (1.0 + raw.t)  # feasible, short of the optimum by that much
            return RawAnswer(raw.status, raw.message, raw.z * (t / raw.t), t, raw.dual)

        monkeypatch.setattr(solver, "_run", short)
        sols = [solver.solve(row) for row in d]
        assert [s.status for s in sols] == [status] * len(d), [s.message for s in sols]
        if status == "optimal":
            assert_allclose([s.scale for s in sols], exact, rtol=1e-12)
        else:
            assert all("not proved optimal" in s.message for s in sols)


# ============================================================================ Accuracy and speed (non-timing)
def test_the_four_channel_hover_set_and_the_disturbance_set_have_the_stated_sizes(rms_evtol8):
    """README l. 346-350: the containment benchmark's evtol8 case is 9,899 points × 100 facets, from 98 trims,
    with 3,456 grid directions."""
    r = rms_evtol8
    assert r.disturbance.points.shape == (9899, 4) and r.ams.n_facets == 100
    assert r.disturbance.trim.status.size == 98 and r.n_directions == 3456


# ============================================================================ Controllability
def _readme_block_after(marker: str) -> list[str]:
    i = README.index(marker)
    start = README.index("```\n", i) + 4
    return README[start:README.index("```", start)].rstrip("\n").splitlines()


def test_alloc_rms_prints_the_readme_block(tmp_path):
    """README l. 376-381: ``alloc rms`` prints the exact verdict, its binding case, the searched worst direction
    and the grid verdict exactly as the README shows them (every printed digit)."""
    shown = _readme_block_after("On the reference vehicle with the paper's requirements (`alloc rms`, one run):")
    assert len(shown) == 4
    code, out, err = run_cli(["rms", "--no-figures", "--out", str(tmp_path / "r")])
    assert code == 0, err
    printed = out.splitlines()
    for line in shown:
        assert line in printed, f"not printed: {line}\nprinted:\n{out}"


def test_the_direction_study_table_is_what_the_code_computes(rms_evtol8):
    """README l. 383-390: each grid's directions, min(m) and failure % (grid), the searched worst m and the
    exact required scale, to the printed digits; the grid's min(m) falls with resolution, never to the searched one."""
    from alloc.controllability.rms import direction_study

    rows = table_rows(section("The grid never converges toward", "The failing band is thin"))[2:]
    assert [r[0] for r in rows] == ["6 × 6 × 12", "12 × 12 × 24", "24 × 24 × 48", "48 × 48 × 96"]
    counts = [tuple(int(n) for n in r[0].split(" × ")) for r in rows]
    study = direction_study(EVTOL, rms_evtol8.requirements, counts)
    searched = rms_evtol8.worst_direction.margin  # the search does not depend on the grid (tested to 1e-6 elsewhere)
    for (c, res), row in zip(study, rows):
        assert res.n_directions == number(row[1]), c
        assert f"{res.min_margin:.3f}" == row[2], c
        assert f"{res.failure_percent:.2f} %" == row[3], c
        assert f"{res.exact.required_scale:.3f}" == row[5], c
        assert f"{searched:.3f}".replace("-", "−") == row[4], c
    # each row's own search (started from its grid and the disturbance points) finds the same margin
    for c, res in study:
        assert res.worst_direction.margin == pytest.approx(searched, abs=1e-6), c
    mins = [res.min_margin for _, res in study]
    assert mins == sorted(mins, reverse=True) and min(mins) > 0 > searched


def test_the_failing_band_lies_near_p_to_r_of_minus_0_44_between_grid_scales_1000_and_120(rms_evtol8):
    """README l. 392-393: the worst direction has ṗ:ṙ ≈ −0.44 (SI); the grid's channel scales are 1000 and 120 °/s²."""
    r = rms_evtol8
    d = dict(zip(r.channels, r.worst_direction.direction))
    assert round(d["p_dot"] / d["r_dot"], 2) == -0.44
    assert r.requirements.scales["p_dot"] == math.radians(1000.0) and r.requirements.scales["r_dot"] == math.radians(120.0)


def test_one_rotor_off_required_scale_falls_to_0_27_to_0_41_with_0_percent_grid_failure(rms_evtol8):
    """README l. 393-394: with one rotor off the required scale falls to 0.27-0.41 while the grid reports 0.00 %
    failure for every case (and hover is kept in each)."""
    from alloc.controllability.failures import analyse_failures

    cases = [c for c in analyse_failures(EVTOL, rms=rms_evtol8).cases if c.label != "nominal"]
    assert len(cases) == 8 and all(c.hover_possible for c in cases)
    scales = [c.required_scale for c in cases]
    assert (round(min(scales), 2), round(max(scales), 2)) == (0.27, 0.41)
    assert all(c.failure_percent == 0.0 for c in cases)
    assert max(scales) < rms_evtol8.exact.required_scale


# ============================================================================ Allocators
COMPARE_SETS = {"evtol8 hover": "rotor8", "ADMIRE": "admire", "F-18 HARV": "f18_harv"}


@pytest.fixture(scope="module")
def comparisons():
    """``alloc compare``'s defaults (10,000 demands, 2,000 coverage directions, seed 0) on the three README sets."""
    from alloc.allocation import compare_allocators
    from alloc.runtime.data import builtin_set_path
    from alloc.runtime.files import load_set

    return {name: compare_allocators(load_set(builtin_set_path(name)), n_demands=10_000, n_directions=2000, seed=0, repeats=1)
            for name in COMPARE_SETS.values()}


def _compare_table() -> dict[str, dict[str, str]]:
    rows = table_rows(section("`alloc compare`, 10,000 demands, seed 0:", "The HARV pseudo-inverse ratio"))
    header = [h.split(" (")[0] for h in rows[0]]
    out = {}
    for row in rows[2:]:
        name = next(v for k, v in COMPARE_SETS.items() if row[0].startswith(k))
        out[name] = dict(zip(header[1:], row[1:]))
    return out


def test_the_allocator_comparison_table_is_what_compare_computes(comparisons):
    """README l. 410-414: each allocator's share of the AMS on the three sets, the exact ones and the ray
    estimates with their Monte-Carlo standard error, to the printed digits."""
    table = _compare_table()
    assert sorted(table) == sorted(COMPARE_SETS.values())
    for name, cells in table.items():
        for label, cell in cells.items():
            cov = comparisons[name].row(label).coverage
            if cell.endswith("exact"):
                assert cov.exact, (name, label)
                digits = 0 if label == "direct" else 2
                assert cell == f"{100 * cov.ratio:.{digits}f} % exact", (name, label, cov.ratio)
            else:
                assert not cov.exact, (name, label)
                assert cell == f"{100 * cov.ratio:.2f} % ± {100 * cov.standard_error:.2f}", (name, label, cov)


def test_no_allocator_violates_a_limit_and_direct_allocation_meets_demands_to_the_stated_order(comparisons):
    """README l. 417-418: no allocator violates a limit; direct allocation meets every attainable demand to
    2e-14 (rotor8), 2e-15 (ADMIRE) and 3e-16 (HARV) — here read as the order of the largest error (below 1.5 x)."""
    stated = {"rotor8": 2e-14, "admire": 2e-15, "f18_harv": 3e-16}
    for name, res in comparisons.items():
        assert all(row.limit_violations == 0 for row in res.rows), name
        err = res.row("direct").inside_error_max
        assert stated[name] / 2 < err < 1.5 * stated[name], (name, err)


def test_direct_allocation_errors_are_below_the_readme_bounds(comparisons):
    """README l. 417-418: direct allocation meets every attainable demand to below 3e-14 (rotor8), 3e-15 (ADMIRE),
    4e-16 (HARV); measured 2.1e-14, 2.7e-15, 3.4e-16 (the bounds leave rounding of another BLAS some room)."""
    stated = {"rotor8": 3e-14, "admire": 3e-15, "f18_harv": 4e-16}
    for name, bound in stated.items():
        assert comparisons[name].row("direct").inside_error_max <= bound, name


def test_wls_in_omega_squared_units_reaches_nothing_and_qcat_gamma_leaves_harv_at_0_64_percent():
    """README l. 419-423: WLS is not invariant to the inputs' units (evtol8's hover AMS in ω²: 0 %, against
    100 % in u/u_max); QCAT's γ = 1e6 reaches 0.64 % of HARV; the presets: ``wls`` γ = 1e10, ``wls-qcat`` 1e6."""
    from alloc.allocation import PRESETS, coverage
    from alloc.runtime.data import builtin_set_path
    from alloc.runtime.files import load_set

    assert PRESETS["wls"].options.gamma == 1e10 and PRESETS["wls-qcat"].options.gamma == 1e6
    omega2 = hover_ams(EVTOL, channels=("n_z", "p_dot", "r_dot"))
    wls = PRESETS["wls"]
    cov = coverage(omega2, wls.method, options=wls.options, n_directions=2000, seed=0, tol=1e-6 * omega2.size)
    assert f"{100 * cov.ratio:.2f}" == "0.00"
    harv = load_set(builtin_set_path("f18_harv"))
    qcat = PRESETS["wls-qcat"]
    cov = coverage(harv, qcat.method, options=qcat.options, n_directions=2000, seed=0, tol=1e-6 * harv.size)
    assert f"{100 * cov.ratio:.2f}" == "0.64"


# ============================================================================ the reference vehicle
def test_evtol8_rotors_are_the_specified_ones_and_their_yaw_parts_add():
    """README l. 427-431: 0.5 m rotors, C_T 0.09, C_N 0.0045, ω ≤ 650 rad/s, tilt φ = 5° in the paper's pattern,
    spins such that tilt-induced and reaction yaw add (same sign for every rotor)."""
    from alloc.aircraft.rotors import rotor_forces_moments

    p = EVTOL
    assert p.omega_max_rad_s == 650.0
    assert p.thrust_per_u == pytest.approx(0.09 * 1.225 * 0.5**4 / (4 * math.pi**2), rel=1e-15)
    assert p.torque_per_u == pytest.approx(0.0045 * 1.225 * 0.5**5 / (4 * math.pi**2), rel=1e-15)
    assert_allclose(np.degrees(p.tilts_rad), 5.0 * np.array([1, -1, 1, -1, -1, 1, -1, 1]), rtol=1e-15)
    for i, rotor in enumerate(p.rotors):
        u = np.zeros(p.n_rotors)
        u[i] = 1.0
        yaw = rotor_forces_moments(p, u, p.tilts_rad)[1][2]
        reaction = rotor.spin * p.torque_per_u
        tilt_induced = yaw - reaction
        assert np.sign(tilt_induced) == np.sign(reaction) != 0, (rotor.name, tilt_induced, reaction)


def test_aero_table_is_a_2_5_degree_grid_over_the_whole_envelope():
    """README l. 434-435: ``data/aero/evtol8.csv`` tabulates α ∈ [−180°, 180°] × β ∈ [−90°, 90°] on a 2.5° grid."""
    table = np.loadtxt(ROOT / "data" / "aero" / "evtol8.csv", delimiter=",", skiprows=1)
    alpha, beta = np.unique(table[:, 0]), np.unique(table[:, 1])
    assert_allclose(alpha, np.arange(-180.0, 180.0 + 1e-9, 2.5), rtol=0, atol=0)
    assert_allclose(beta, np.arange(-90.0, 90.0 + 1e-9, 2.5), rtol=0, atol=0)
    assert table.shape[0] == alpha.size * beta.size == 145 * 73


# ============================================================================ Tilt optimization
def _design_row(label: str) -> list[str]:
    rows = table_rows(section("## Tilt optimization on evtol8", "Other objectives and constraints"))
    return next(r for r in rows if r[0] == label)


def _point_cells(pt) -> list[str]:
    return [f"{pt.cost:.2f}", f"{pt.cost_mean:.4f}", f"{pt.cost_hull:.2f}", f"{pt.oei_worst_cost:.2f}",
            f"{pt.condition_number_scaled:.2f}", f"{pt.condition_number_force_moment:.2f}", f"{pt.required_scale:.3f}",
            f"{pt.min_margin:.3f}", f"{pt.mean_margin:.3f}", f"{pt.unique['cost']:.2f}"]


@pytest.fixture(scope="module")
def default_study():
    """``alloc optimize --mode both`` with the defaults (evtol8, seed 0): the problem and the study."""
    from alloc.controllability.design import DesignProblem, design_study

    problem = DesignProblem(EVTOL)
    return problem, design_study(problem, mode="both", seed=0)


def test_the_multi_variable_row_is_what_optimize_both_computes(default_study):
    """README l. 455, 468, 488-489: the multi-variable design's angles and every printed digit of its row; its J
    is no worse than the single-variable or the mirror-symmetric optimum it starts from; every design has 0.00 %
    failure on the vertex grid."""
    problem, study = default_study
    row = _design_row("multi variable")
    tilts = study.designs["multi"]
    assert row[1].replace("−", "-").split() == [f"{x:+.1f}" for x in np.degrees(tilts)]
    pt = study.points["multi"]
    assert row[2:] == _point_cells(pt)
    assert pt.cost <= study.points["single"].cost and pt.cost <= problem.point(study.mirror_symmetric).cost
    assert all(p.failure_percent == 0.0 for p in study.points.values())


#: The README's option table rows and the DesignProblem options they name.
OPTIONS = {
    "(default)": {},
    "`--cost-vertices hull`": {"cost_vertices": "hull"},
    "`--condition force_moment`": {"condition_definition": "force_moment"},
    "`--failure-objective worst`": {"failure_objective": "worst"},
    "`--objective required_scale`": {"objective": "required_scale"},
}


def _option_rows() -> dict[str, list[str]]:
    rows = table_rows(section("Other objectives and constraints", "Every design has 0.00 % failure"))[2:]
    return {next(k for k in OPTIONS if r[0].startswith(k)): r for r in rows}


@pytest.mark.parametrize("option", list(OPTIONS))
def test_the_single_angle_of_each_option_row(option):
    """README l. 460-466, 471: the single-variable angle each option finds (11.4°, 16.6°, 11.4°, 9.5°, 19.9°);
    the required-scale optimum at 19.9° lies next to the paper's 19.8°."""
    from alloc.controllability.design import DesignProblem, optimize_single

    row = _option_rows()[option]
    tilts = optimize_single(DesignProblem(EVTOL, **OPTIONS[option]), seed=0)
    assert f"{np.degrees(np.max(np.abs(tilts))):.1f}°" == row[1]
    assert np.allclose(np.abs(tilts), np.abs(tilts[0]), rtol=0, atol=0) and np.array_equal(np.sign(tilts), np.sign(EVTOL.tilts_rad))


def test_the_multi_variable_columns_of_three_option_rows(default_study):
    """README l. 462-464: the multi-variable J, J hull, both condition numbers and the required scale of the
    default row, ``--cost-vertices hull`` and ``--condition force_moment`` (the other two rows' searches take
    20-45 s each: not run here)."""
    from alloc.controllability.design import DesignProblem, design_study

    rows = _option_rows()
    runs = [("(default)", default_study[1].points["multi"])]
    for option in ("`--cost-vertices hull`", "`--condition force_moment`"):
        runs.append((option, design_study(DesignProblem(EVTOL, **OPTIONS[option]), mode="both", seed=0).points["multi"]))
    for option, pt in runs:
        assert rows[option][2:] == [f"{pt.cost:.2f}", f"{pt.cost_hull:.2f}", f"{pt.condition_number_scaled:.2f}",
                                    f"{pt.condition_number_force_moment:.2f}", f"{pt.required_scale:.3f}"], option


def test_the_percentages_quoted_are_those_of_the_tables():
    """README l. 469-472, 481: 2.4 % more J for the required-scale design, 0.3 % of J for 2.4 % of OEI J, and the
    comparison's −2.4 %, −3.3 % (all vertices), −6.6 %, −8.5 % (hull), the paper's −20 %, −23 %, and 3,456 / 3.4 ≈ 1,000."""
    from alloc.controllability.paper import PAPER_DESIGN_TABLE


    def pct(a: float, b: float) -> float:
        return round(100 * (a / b - 1), 1)

    opt = {k: [number(c) for c in r[2:]] for k, r in _option_rows().items()}
    oei = number(_option_rows()["`--failure-objective worst`"][0].split("OEI worst")[1])
    j = {label: [number(c) for c in _design_row(label)[2:]] for label in ("initial", "single variable", "multi variable")}
    assert pct(opt["`--objective required_scale`"][0], opt["(default)"][0]) == 2.4
    assert pct(opt["`--failure-objective worst`"][0], opt["(default)"][0]) == 0.3
    assert pct(oei, j["multi variable"][3]) == -2.4
    comparison = table_rows(section("### Comparison with the paper", "Assumptions of alloc"))
    j_row = next(r for r in comparison if r[0].startswith("J initial"))
    assert f"all vertices {j['initial'][0]:.2f} → {j['single variable'][0]:.2f} → {j['multi variable'][0]:.2f}" in j_row[2]
    assert f"hull vertices {j['initial'][2]:.2f} → {j['single variable'][2]:.2f} → {j['multi variable'][2]:.2f}" in j_row[2]
    (all_1, all_2), (hull_1, hull_2) = [(number(a), number(b)) for a, b in re.findall(r"\(([−\d.]+) %, ([−\d.]+) %\)", j_row[2])]
    assert (pct(j["single variable"][0], j["initial"][0]), pct(j["multi variable"][0], j["initial"][0])) == (all_1, all_2)
    assert (pct(j["single variable"][2], j["initial"][2]), pct(j["multi variable"][2], j["initial"][2])) == (hull_1, hull_2)
    paper = [PAPER_DESIGN_TABLE[k][0] for k in ("initial", "single", "multi")]
    assert j_row[1] == f"{paper[0]} → {paper[1]} → {paper[2]} (−20 %, −23 %)"
    assert (round(100 * (paper[1] / paper[0] - 1)), round(100 * (paper[2] / paper[0] - 1))) == (-20, -23)
    assert round(3456 / 3.4, -2) == 1000.0
    cond_row = next(r for r in comparison if r[0].startswith("condition number"))
    assert cond_row[1].startswith(" → ".join(str(PAPER_DESIGN_TABLE[k][1]) for k in ("initial", "single", "multi")))
    assert f"cond F/M {j['initial'][5]:.2f} → {j['single variable'][5]:.2f} → {j['multi variable'][5]:.2f}" in cond_row[2]
    assert f"cond(S B) {j['initial'][4]:.2f} → {j['single variable'][4]:.2f} → {j['multi variable'][4]:.2f}" in cond_row[2]


def test_at_19_8_degrees_cond_sb_is_9_60_at_the_limit():
    """README l. 482: at the paper's 19.8° cond(S B) = 9.60, at the limit 10, while cond F/M = 3.44."""
    from alloc.controllability.design import DesignProblem

    problem = DesignProblem(EVTOL)
    conds = problem.condition_numbers(np.sign(EVTOL.tilts_rad) * np.radians(19.8))
    assert (f"{conds['scaled']:.2f}", f"{conds['force_moment']:.2f}") == ("9.60", "3.44")
    assert problem.condition_limit == 10.0 and conds["scaled"] < problem.condition_limit


def _quad4_sweep_conditions() -> np.ndarray:
    from alloc.controllability.design import DesignProblem

    quad = load_plant("quad4")
    problem = DesignProblem(quad)
    signs = np.where(np.sign(quad.tilts_rad) == 0, 1.0, np.sign(quad.tilts_rad))  # a zero file tilt counts as +
    return np.array([problem.condition_number(signs * np.radians(deg)) for deg in np.round(np.arange(-10.0, 50.0 + 1e-9, 0.1), 1)])


def test_quad4_has_no_feasible_tilt_cond_sb_is_at_least_19_87():
    """README l. 472-474: on quad4 no design meets cond(S B) <= 10: it is at least 19.87 over the whole sweep."""
    conds = _quad4_sweep_conditions()
    assert conds.size == 601 and f"{conds.min():.2f}" == "19.87" and conds.min() > 10


def test_the_assumptions_the_paper_does_not_state():
    """README l. 486-487: q̇_max = 90 °/s², ṙ_max = 30 °/s², ṗ_max = 90 °/s², Δn_z,max = 3/g; rays start at hover."""
    from alloc.controllability.requirements import Requirements

    req = Requirements()
    assert req.maneuver == {"n_z": 3.0 / 9.81, "p_dot": math.radians(90.0), "q_dot": math.radians(90.0), "r_dot": math.radians(30.0)}
    assert_allclose(hover_ams(EVTOL).origin, [1.0, 0.0, 0.0, 0.0], rtol=1e-15, atol=1e-15)


# ============================================================================ Sweeps
def test_default_executors_are_process_for_uncertainty_and_serial_elsewhere():
    """README l. 495, 501-504: a process pool is the default of ``alloc uncertainty``; failures, rms (studies) and
    optimize default to serial."""
    parser = build_parser()
    assert parser.parse_args(["uncertainty"]).executor == "process"
    for command in ("failures", "rms", "optimize"):
        assert parser.parse_args([command]).executor == "serial", command


def test_sweep_process_pools_run_one_blas_thread_per_worker(monkeypatch):
    """README l. 498: the sweep commands start process pools with one BLAS thread per worker (and leave the
    parent's environment as it was)."""
    from alloc.cli._common import sweep_executor

    names = ["OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"]
    for name in names:
        monkeypatch.delenv(name, raising=False)
    with sweep_executor("process", 2, None) as ex:  # one worker would run in this process
        assert ex.map(os.getenv, names * 2) == ["1"] * 6
    assert all(name not in os.environ for name in names)


# ============================================================================ Layout, documentation, development
def test_the_layout_and_development_files_exist():
    """README l. 119-126, 506-528: the modules of the layout, the examples the tests run, .ci/run, tools/mutation.*."""
    import importlib

    for module in ("errors", "_validate", "plots", "aircraft.channels", "aircraft.trim", "aircraft.frames", "geometry.kernels",
                   "geometry.facet_updates", "rays.methods", "rays.geometric", "rays.verify", "rays.lp", "allocation",
                   "controllability.requirements", "controllability.margins", "controllability.containment",
                   "controllability.rms", "controllability.failures", "controllability.uncertainty",
                   "controllability.design_set", "controllability.design", "controllability.paper", "runtime.executor",
                   "runtime.files", "runtime.data", "cli._common"):
        importlib.import_module(f"alloc.{module}")
    from alloc.cli import COMMANDS

    for command in COMMANDS:
        module = importlib.import_module(f"alloc.cli.{command}")
        assert callable(module.add_parser) and callable(module.run), command
    for path in ("docs/index.md", ".ci/run", "tools/mutation.sh", "tools/mutation.md", "LICENSE", "CITATION.cff", "CHANGELOG.md"):
        assert (ROOT / path).is_file(), path
    examples = sorted(p.name for p in (ROOT / "examples").glob("*.py"))
    tested = (ROOT / "tests" / "test_examples.py").read_text(encoding="utf-8")
    assert "own_matrix.py" in examples and all(name in tested for name in examples), examples
