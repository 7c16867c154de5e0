"""Trim against the rotor limits: status ``exceeds_limits``, its bound and its ratio (issue 24, point 4).

A trim's force balance (eq. 10) asks the rotors for the total thrust T along body -z; the rotors give,
with zero net moment, a thrust in [T_min, T_max].  The expected numbers here come from the plant files'
numbers directly (read with tomllib): evtol8 has eight rotors tilted ±5° about body x, k_T = C_T ρ D^4/(4π²),
and every rotor at ω_max gives zero moment, so T_max = 8 k_T ω_max² cos 5°.
"""

from __future__ import annotations

import csv
import io
import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from alloc.aircraft import cuboid_boundary_points, hover_ams, load_plant, trim
from alloc.aircraft.trim import NoAero, thrust_limits
from alloc.cli import main
from alloc.controllability.requirements import Requirements
from alloc.controllability.rms import analyse
from alloc.rays import boundary_scale

PLANTS = Path(__file__).resolve().parents[2] / "data" / "plants"
EVTOL = load_plant("evtol8")
QUAD = load_plant("quad4")
ISSUE_LIMITS = np.array([60.0, 60.0, 40.0])  # alloc trim --limits 60 60 40 --counts 2 2 2


def _file_numbers(name: str) -> dict:
    """The rotor type, mass, environment and rotor tilts of a plant file, read without alloc."""
    raw = tomllib.loads((PLANTS / f"{name}.toml").read_text(encoding="utf-8"))
    rt = raw["rotor_type"]
    k_t = rt["thrust_coefficient"] * raw["environment"]["rho_kg_m3"] * rt["diameter_m"] ** 4 / (4 * math.pi**2)
    return {"k_t": k_t, "omega_min": rt["omega_min_rad_s"], "omega_max": rt["omega_max_rad_s"],
            "weight": raw["mass"]["mass_kg"] * raw["environment"]["g_m_s2"],
            "tilts_deg": [r.get("tilt_deg", 0.0) for r in raw["rotors"]]}


def _issue_trim():
    return trim(EVTOL, cuboid_boundary_points(-ISSUE_LIMITS, ISSUE_LIMITS, (2, 2, 2)))


def test_evtol8_thrust_range_is_every_rotor_at_its_limit():
    f = _file_numbers("evtol8")
    t_max = sum(f["k_t"] * f["omega_max"] ** 2 * math.cos(math.radians(t)) for t in f["tilts_deg"])
    assert len(f["tilts_deg"]) == 8 and f["omega_min"] == 0.0
    t_min_got, t_max_got = thrust_limits(EVTOL)
    assert t_min_got == 0.0
    assert t_max_got == pytest.approx(t_max, rel=1e-13)
    assert t_max == pytest.approx(587.7055676831, rel=1e-12)  # 8 x 73.744 N x cos 5°
    assert t_max / f["weight"] == pytest.approx(2.3963529773, rel=1e-10)  # the issue's "about 2.4 g"


def test_issue_case_exceeds_the_limits_with_the_independent_ratio():
    """The issue: the points with w_C = -40 m/s need n_z 59.79 (14,663 N) and were marked converged."""
    f = _file_numbers("evtol8")
    t_max = sum(f["k_t"] * f["omega_max"] ** 2 * math.cos(math.radians(t)) for t in f["tilts_deg"])
    r = _issue_trim()
    up = r.v_control[:, 2] < 0
    assert list(r.status[up]) == ["exceeds_limits"] * 4 and list(r.status[~up]) == ["negative_thrust"] * 4
    assert r.residual.max() < 1e-8  # the balance itself is solved: only the rotors cannot give it
    assert np.all(r.converged[up]) and not np.any(r.trimmed) and np.array_equal(r.exceeds_limits, up)
    assert r.thrust[up] == pytest.approx([14663.929869, 14663.929869, 14663.731362, 14663.731362], rel=1e-9)
    assert r.n_z[up] == pytest.approx(r.thrust[up] / f["weight"], rel=1e-15)
    assert r.n_z[up] == pytest.approx(59.79, abs=0.005)
    assert list(r.limit[up]) == ["n_z_max"] * 4
    np.testing.assert_allclose(r.limit_ratio[up], r.thrust[up] / t_max, rtol=1e-13)
    assert r.limit_ratio[up] == pytest.approx([24.95115, 24.95115, 24.95081, 24.95081], abs=1e-5)
    assert r.n_z_range == pytest.approx((0.0, t_max / f["weight"]), rel=1e-13)
    # the failed balances carry no limit
    assert list(r.limit[~up]) == [""] * 4 and np.all(np.isnan(r.limit_ratio[~up]))


def test_default_envelope_has_no_point_beyond_the_limits():
    lim = np.array([8.0, 8.0, 3.0])
    r = trim(EVTOL, cuboid_boundary_points(-lim, lim, (5, 5, 5)))
    assert set(r.status) == {"converged"} and np.all(r.trimmed) and not np.any(r.exceeds_limits)
    assert set(r.limit) == {"n_z_max"}
    np.testing.assert_allclose(r.limit_ratio, r.n_z / r.n_z_range[1], rtol=1e-13)
    assert r.limit_ratio.min() == pytest.approx(0.32418, abs=1e-5)  # n_z 0.777 of 2.396
    assert r.limit_ratio.max() == pytest.approx(0.54442, abs=1e-5)  # n_z 1.3046 of 2.396


def test_below_the_idle_thrust_is_also_beyond_the_limits():
    """quad4 idles at ω_min = 50 rad/s: four rotors give at least 4 k_T 50² = 0.1333 N.  Without gravity and
    aerodynamics the trim needs no thrust at all: below the least thrust, limit n_z_min, ratio 0 / T_min = 0."""
    f = _file_numbers("quad4")
    t_min, t_max = (4 * f["k_t"] * w**2 for w in (f["omega_min"], f["omega_max"]))
    assert thrust_limits(QUAD) == pytest.approx((t_min, t_max), rel=1e-13)
    weightless = replace(QUAD, g_m_s2=0.0)
    r = trim(weightless, [0.0, 0.0, 0.0], aero=NoAero())
    assert r.thrust[0] == 0.0 and list(r.status) == ["exceeds_limits"]
    assert list(r.limit) == ["n_z_min"] and r.limit_ratio[0] == 0.0
    idle0 = trim(replace(weightless, omega_min_rad_s=0.0), [0.0, 0.0, 0.0], aero=NoAero())
    assert list(idle0.status) == ["converged"] and idle0.limit_ratio[0] == 0.0


def test_an_asymmetric_layout_is_solved_by_the_lp_and_matches_the_hover_ams():
    """Rotor P1 moved 0.3 m forward: every rotor at ω_max now pitches the aircraft, so the most thrust with
    zero moment (an LP) is less than the box's most; it is the hover AMS's extent along n_z through hover."""
    rotors = list(EVTOL.rotors)
    rotors[0] = replace(rotors[0], position_m=rotors[0].position_m + np.array([0.3, 0.0, 0.0]))
    plant = replace(EVTOL, rotors=tuple(rotors))
    t_min, t_max = thrust_limits(plant)
    along_nz = 1.0 + boundary_scale(hover_ams(plant), [1.0, 0.0, 0.0, 0.0])[0]
    assert t_max / plant.weight_n == pytest.approx(along_nz, rel=1e-7)
    assert t_max < thrust_limits(EVTOL)[1] - 1.0 and t_min == pytest.approx(0.0, abs=1e-9)


def test_no_zero_moment_input_means_nothing_is_available():
    """One quad4 rotor alone, idling at ω_min > 0: its arm and reaction torque give a moment for every input."""
    plant = replace(QUAD, rotors=QUAD.rotors[:1])
    assert all(math.isnan(x) for x in thrust_limits(plant))
    r = trim(plant, [0.0, 0.0, 0.0], aero=NoAero())
    assert list(r.status) == ["exceeds_limits"] and list(r.limit) == ["n_z_max"] and r.limit_ratio[0] == math.inf


def test_trim_command_prints_the_limit_and_exits_1_with_one_summary_line(capsys):
    code = main(["trim", "--limits", "60", "60", "40", "--counts", "2", "2", "2"])
    out, err = capsys.readouterr()
    assert code == 1
    rows = list(csv.DictReader(io.StringIO(out)))
    assert list(rows[0]) == ["u_C", "v_C", "w_C", "theta_deg", "phi_deg", "thrust_N", "n_z", "limit", "limit_ratio",
                             "alpha_deg", "beta_deg", "residual_N", "status"]
    r = _issue_trim()
    assert [row["status"] for row in rows] == list(r.status)
    assert [row["limit"] for row in rows] == list(r.limit)
    up = [row for row in rows if row["status"] == "exceeds_limits"]
    assert len(up) == 4 and all(float(row["limit_ratio"]) == pytest.approx(float(row["thrust_N"]) / thrust_limits(EVTOL)[1], rel=1e-13)
                                for row in up)
    assert err.count("\n") == 1
    assert err == ("alloc: 8 of 8 points did not trim: 4 exceeds_limits (required n_z up to 24.95 times the rotors' "
                   "n_z_max 2.396), 4 negative_thrust (see the status, limit and limit_ratio columns)\n")


def test_trim_command_default_envelope_exits_0_quietly(capsys):
    assert main(["trim"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    rows = list(csv.DictReader(io.StringIO(out)))
    assert {row["status"] for row in rows} == {"converged"} and {row["limit"] for row in rows} == {"n_z_max"}
    assert max(float(row["limit_ratio"]) for row in rows) < 0.55


def test_trim_command_json_has_null_ratio_for_failed_balances(tmp_path, capsys):
    out = tmp_path / "t.json"
    assert main(["trim", "--limits", "60", "60", "40", "--counts", "2", "2", "2", "--out", str(out)]) == 1
    data = json.loads(out.read_text())
    assert data["limit_ratio"][1] is None and data["limit"][1] == "" and data["status"][1] == "negative_thrust"
    assert data["limit_ratio"][0] == pytest.approx(24.95115016, rel=1e-9) and data["limit"][0] == "n_z_max"
    assert capsys.readouterr().err.startswith("alloc: 8 of 8 points did not trim: 4 exceeds_limits")


ISSUE_REQ = Requirements(velocity_limits_m_s=(60.0, 60.0, 40.0), velocity_counts=(2, 2, 2), n_phi=2, n_theta=2,
                         n_beta=(6, 6, 12))


def test_rms_counts_the_trims_beyond_the_limits_and_keeps_their_points():
    res = analyse(EVTOL, ISSUE_REQ)
    tr = res.disturbance.trim
    over = res.limit_exceeding_trims()
    assert [d["v_control"] for d in over] == tr.v_control[tr.exceeds_limits].tolist()
    assert all(d["status"] == "exceeds_limits" and d["limit"] == "n_z_max" for d in over)
    assert [d["ratio"] for d in over] == pytest.approx([24.95115, 24.95115, 24.95081, 24.95081], abs=1e-5)
    assert [d["n_z"] for d in over] == pytest.approx(list(tr.thrust[tr.exceeds_limits] / EVTOL.weight_n), rel=1e-15)
    # kept: the hover point, 4 trims and 4 x (2 x 2) attitude points; the 4 negative-thrust trims are the failed ones
    assert res.disturbance.points.shape[0] == 1 + 4 * (1 + 4)
    assert list(res.disturbance.kind).count("trim") == 4
    assert [d["status"] for d in res.failed_trims()] == ["negative_thrust"] * 4
    report = res.to_dict()
    assert report["n_trims_exceeding_limits"] == 4 and report["trims_exceeding_limits"] == over
    assert report["failed_trims"] == res.failed_trims() and report["n_trim_points"] == 8
    limits = report["trim_limits"]
    assert limits["thrust_N"] == pytest.approx([0.0, 587.7055676831], rel=1e-12)
    assert limits["n_z"] == pytest.approx([0.0, 2.3963529773], rel=1e-10)
    assert "stay in the disturbance set" in limits["definition"] and "zero net moment" in limits["definition"]
    json.dumps(report)  # JSON-ready as it is


def test_rms_json_reports_the_count(tmp_path):
    req = tmp_path / "r.toml"
    req.write_text("[envelope]\nlimits_m_s = [60.0, 60.0, 40.0]\ncounts = [2, 2, 2]\n[attitude]\nn_phi = 2\nn_theta = 2\n"
                   "[directions]\nn_beta = [6, 6, 12]\n")
    assert main(["rms", "--requirements", str(req), "--out", str(tmp_path / "o"), "--no-figures", "--quiet"]) == 0
    data = json.loads((tmp_path / "o" / "rms.json").read_text())
    assert data["n_trims_exceeding_limits"] == 4 and len(data["trims_exceeding_limits"]) == 4
    assert len(data["failed_trims"]) == 4 and data["n_disturbance_points"] == 21


def test_rms_with_the_paper_envelope_has_none():
    res = analyse(EVTOL, Requirements(n_phi=2, n_theta=2, n_beta=(6, 6, 12)))
    report = res.to_dict()
    assert report["n_trims_exceeding_limits"] == 0 and report["trims_exceeding_limits"] == [] and report["failed_trims"] == []
