"""The RMS/AMS comparison (:mod:`alloc.controllability.rms`): each part of ``analyse`` against an LP or a
closed form, the verdicts, the result's records and the ``alloc rms`` command.

Value tests use the corner case of ``conftest.corner_case`` (quad4 with one constant aerodynamic coefficient on
the 8 corners of the ±(8, 8, 3) m/s envelope), where every number can be written down; the reference vehicle
evtol8 is checked against LPs.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import OneCoefficient, corner_case
from numpy.testing import assert_allclose
from scipy.optimize import linprog

from alloc import boundary_scale
from alloc.aircraft import load_plant
from alloc.cli import main
from alloc.controllability.containment import exact_containment
from alloc.controllability.directions import maneuver_scale
from alloc.controllability.requirements import Requirements
from alloc.controllability.rms import analyse

EVTOL = load_plant("evtol8")
PLANT, REQ = corner_case()


class LiftWhenClimbing:
    """C_Z = -3 (25.2 N up, more than the 14.7 N weight) where the air comes from above (α < 0), else nothing:
    the envelope corners with w_C = -3 m/s need a negative thrust, the others trim level."""

    def coefficients(self, alpha_rad, beta_rad):
        a = np.atleast_1d(np.asarray(alpha_rad, float))
        out = np.zeros((a.size, 6))
        out[:, 2] = np.where(a < 0, -3.0, 0.0)
        return out


# ---------------------------------------------------------------------------- analyse and its parts
def test_disturbance_hull_scale_matches_an_lp_over_its_points(evtol8_rms):
    """max λ with λ d a convex combination of the disturbance points, for a few directions."""
    pts = evtol8_rms.disturbance.points
    n = pts.shape[0]
    for i in range(0, evtol8_rms.n_directions, 577):
        d = evtol8_rms.directions[i]
        A = np.zeros((5, n + 1))
        A[:4, :n], A[:4, n], A[4, :n] = pts.T, -d, 1.0
        lp = linprog(np.r_[np.zeros(n), -1.0], A_eq=A, b_eq=[0, 0, 0, 0, 1], bounds=[(0, None)] * (n + 1), method="highs")
        assert lp.status == 0
        assert evtol8_rms.a_disturbance[i] == pytest.approx(-lp.fun, rel=1e-7)


def test_attainable_part_matches_lp_and_metrics_are_recomputable(evtol8_rms):
    pick = np.arange(0, evtol8_rms.n_directions, 97)
    assert_allclose(evtol8_rms.a_attainable[pick], boundary_scale(evtol8_rms.ams, evtol8_rms.directions[pick], method="lp:highs"), rtol=1e-9)
    assert_allclose(evtol8_rms.a_required, evtol8_rms.a_disturbance + evtol8_rms.a_maneuver, rtol=0)
    m = (evtol8_rms.a_attainable - evtol8_rms.a_required) / evtol8_rms.a_attainable
    assert_allclose(evtol8_rms.margin, m, rtol=1e-15)
    assert evtol8_rms.mean_margin == pytest.approx(np.mean(m))
    assert evtol8_rms.min_margin == pytest.approx(np.min(m))
    assert evtol8_rms.failure_percent == pytest.approx(100 * np.mean(m < 0))
    assert evtol8_rms.grid_controllable == bool(np.min(evtol8_rms.a_attainable - evtol8_rms.a_required) >= 0)
    assert evtol8_rms.controllable == (evtol8_rms.exact.required_scale >= 1.0)
    worst = evtol8_rms.worst(5)
    assert [w["margin"] for w in worst] == sorted(w["margin"] for w in worst)
    assert worst[0]["margin"] == pytest.approx(evtol8_rms.min_margin)


def test_mirror_symmetric_vehicle_gives_mirror_symmetric_margins(evtol8_rms):
    """evtol8 is left-right symmetric: (n_z, p, q, r) and (n_z, -p, q, -r) have the same margins."""
    d = np.random.default_rng(3).standard_normal((300, 4)) * [2.0, 17.0, 17.0, 2.0]
    d /= np.linalg.norm(d, axis=1)[:, None]
    mirror = d * [1, -1, 1, -1]
    req = evtol8_rms.requirements
    limits = [req.maneuver[c] for c in req.channels]
    for scale in (evtol8_rms.disturbance.hull.ray_scale, lambda x: maneuver_scale(x, limits), lambda x: boundary_scale(evtol8_rms.ams, x)):
        assert_allclose(scale(d), scale(mirror), rtol=1e-7)


def test_impossible_requirement_shows_as_failures():
    req = Requirements(n_phi=3, n_theta=3, maneuver={"n_z": 3.0, "p_dot": 1.5, "q_dot": 1.5, "r_dot": 0.5})  # 3 g up and down
    res = analyse(EVTOL, req)
    assert res.failure_percent > 10 and not res.controllable and res.min_margin < 0


def test_uniform_directions_and_three_channels():
    req = Requirements(channels=("n_z", "p_dot", "r_dot"), directions="uniform", n_uniform=500, n_phi=3, n_theta=3)
    res = analyse(EVTOL, req)
    assert res.directions.shape == (500, 3) and res.direction_kind == "uniform"
    assert res.ams.k == 3
    grid = analyse(EVTOL, req.with_(directions="grid"))
    assert grid.n_directions == 12 * 24


def test_analyse_reuses_a_given_disturbance_set_and_applies_the_tilts():
    """A given disturbance set is used as it is (not recomputed); tilts change the effectiveness matrix; the
    wall times are reported per stage, each within the call's own duration."""
    import time

    from alloc.aircraft import effectiveness_matrix

    first = analyse(PLANT, REQ, aero=OneCoefficient(3, 0.2))
    again = analyse(PLANT, REQ, disturbance=first.disturbance)
    assert again.disturbance is first.disturbance and np.array_equal(again.margin, first.margin)
    assert set(again.seconds) == {"directions", "ams", "a_disturbance", "a_maneuver", "a_attainable"}
    tilts = np.radians([5.0, 5.0, 5.0, 5.0])
    t0 = time.perf_counter()
    tilted = analyse(PLANT, REQ, tilts=tilts, aero=OneCoefficient(3, 0.2))
    elapsed = time.perf_counter() - t0
    assert_allclose(tilted.ams.B, effectiveness_matrix(PLANT, tilts), rtol=1e-15)
    assert not np.allclose(tilted.ams.B, first.ams.B)
    assert set(tilted.seconds) == {"trim", "disturbance_points", "hull", "directions", "ams", "a_disturbance",
                                   "a_maneuver", "a_attainable"}
    assert all(0.0 <= t <= elapsed for t in tilted.seconds.values())
    assert set(tilted.disturbance.seconds) == {"trim", "disturbance_points", "hull"}


# ----------------------------------------------------------------------------- the result's records
def test_exact_dict_reports_the_containment_with_its_sources(rolling):
    ex = rolling.exact
    again = exact_containment(rolling.ams, rolling.disturbance.points, [REQ.maneuver[c] for c in rolling.channels])
    assert ex.required_scale == again.required_scale and ex.disturbance_scale == again.disturbance_scale
    out = rolling.exact_dict()
    assert out["controllable"] is ex.controllable
    assert out["disturbance_points_outside"] == ex.disturbance_points_outside
    assert out["n_disturbance_points"] == 41
    assert out["disturbance_scale"] == ex.disturbance_scale and out["required_scale"] == ex.required_scale
    for key, binding in (("binding", ex.required_binding), ("disturbance_binding", ex.disturbance_binding)):
        assert out[key]["facet"] == binding.facet and out[key]["scale"] == binding.scale
        assert out[key]["source"] == rolling.disturbance.describe(binding.point_index)
    assert out["worst_point"]["index"] == ex.worst_point_index
    assert out["worst_point"]["violation"] == ex.worst_point_violation
    assert out["worst_point"]["scale"] == ex.worst_point_scale
    assert out["outside_indices"] == [int(i) for i in ex.outside_indices]
    assert out["definition"] == (
        "disturbance_scale: largest s with s*D inside the AMS; required_scale: largest s with s*(D + M) inside "
        "(every disturbance with every maneuver, Minkowski sum); controllable: required_scale >= 1 "
        "(null, undecided, when a trim failed or the scale is not finite: see verdicts)")


def test_a_disturbance_set_at_hover_only_has_no_disturbance_binding():
    """Level attitudes only, no aerodynamics: D is the hover point, its containment scale is infinite (null in
    the report) and it has no binding facet; the required scale is the maneuver box's alone."""
    quad = load_plant("quad4")
    req = REQ.with_(phi_range_rad=(0.0, 0.0), theta_range_rad=(0.0, 0.0))
    res = analyse(quad, req)
    out = res.exact_dict()
    assert out["disturbance_scale"] is None and out["disturbance_binding"] is None
    assert out["binding"] is not None and out["required_scale"] == res.exact.required_scale
    assert math.isfinite(res.exact.required_scale)


def test_failed_trims_are_listed_with_their_airspeed_status_and_residual():
    """The four corners with w_C = -3 m/s would need negative thrust; the four with w_C = +3 m/s trim level."""
    res = analyse(PLANT, REQ, aero=LiftWhenClimbing())
    failed = res.failed_trims()
    tr = res.disturbance.trim
    assert len(failed) == 4
    assert sorted(f["v_control"][2] for f in failed) == [-3.0] * 4
    for f in failed:
        i = int(np.flatnonzero(np.all(tr.v_control == f["v_control"], axis=1))[0])
        assert f["status"] == "negative_thrust" == str(tr.status[i])
        assert f["residual_N"] == float(tr.residual[i])
    assert np.count_nonzero(tr.converged) == 4
    assert res.disturbance.points.shape[0] == 1 + 4 + 4 * 4
    report = res.to_dict()
    assert report["failed_trims"] == failed and report["n_trim_points"] == 8


def test_report_holds_the_settings_metrics_and_verdicts(rolling):
    out = rolling.to_dict()
    assert out["plant"] == "quad4" and out["channels"] == ["n_z", "p_dot", "q_dot", "r_dot"]
    assert out["requirements"] == REQ.to_dict() and out["direction_kind"] == "grid"
    assert out["n_directions"] == 432 and out["n_disturbance_points"] == 41 and out["n_trim_points"] == 8
    assert out["failed_trims"] == []
    assert out["mean_margin"] == rolling.mean_margin and out["min_margin"] == rolling.min_margin
    assert out["failure_percent"] == rolling.failure_percent
    assert out["controllable"] is rolling.controllable and out["grid_controllable"] is rolling.grid_controllable
    assert out["exact"] == rolling.exact_dict()
    # hover lies on the flat disturbance hull's boundary (every non-hover point at the same p_dot): the certificate
    # does not apply, so the directional verdict is undecided (null) with that reason, never a guess
    assert out["directional_controllable"] is None and out["verdicts"]["directional_controllable"]["value"] is None
    assert "the certificate does not apply" in out["verdicts"]["directional_controllable"]["reason"]
    assert out["worst_direction"] == rolling.worst_direction.to_dict(channels=rolling.channels)
    assert out["worst_directions"] == rolling.worst(10) and len(out["worst_directions"]) == 10
    assert out["units"] == "directions and accelerations in SI: n_z in 1 (deviation from hover), rates in rad/s^2"
    worst = rolling.worst(3)
    order = np.argsort(rolling.margin, kind="stable")[:3]
    assert [w["index"] for w in worst] == order.tolist()
    assert worst[0]["margin"] == float(rolling.margin[order[0]]) == rolling.min_margin
    assert worst[0]["a_required"] == pytest.approx(worst[0]["a_disturbance"] + worst[0]["a_maneuver"], rel=1e-15)
    assert set(worst[0]["direction"]) == {"n_z", "p_dot", "q_dot", "r_dot"}


def test_worst_lists_ten_by_default_with_every_part(rolling):
    worst = rolling.worst()
    assert len(worst) == 10
    i = worst[0]["index"]
    assert worst[0]["a_attainable"] == float(rolling.a_attainable[i])
    assert worst[0]["a_disturbance"] == float(rolling.a_disturbance[i]) and worst[0]["a_maneuver"] == float(rolling.a_maneuver[i])
    assert worst[0]["direction"] == dict(zip(rolling.channels, rolling.directions[i].tolist()))


def test_worst_keeps_equal_margins_in_direction_order(rolling):
    """Ties are listed by direction index (a stable sort), so the report does not depend on the sort's internals."""
    tied = replace(rolling, margin=np.tile([0.0, 1.0], rolling.n_directions // 2))
    assert [w["index"] for w in tied.worst(12)] == list(range(0, 24, 2))
    assert rolling.to_dict()["timings"] == rolling.seconds and "seconds" not in rolling.to_dict()


def test_evtol8_result_reports_the_exact_verdict_and_traces_the_binding_case(evtol8):
    """rms.json's exact keys: the count, both scales, the binding point's airspeed and attitude, the worst direction."""
    r, limits, _ = evtol8
    data = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert data["controllable"] is False and data["grid_controllable"] is True
    ex = data["exact"]
    assert ex["disturbance_points_outside"] == 440 and ex["n_disturbance_points"] == r.disturbance.points.shape[0]
    assert ex["required_scale"] == pytest.approx(r.exact.required_scale, rel=0) and ex["required_scale"] < ex["disturbance_scale"] < 1
    b = ex["binding"]
    src = b["source"]
    # the traced point is recomputed from its airspeed and attitude by the same equations (15-19) as the set
    from alloc.aircraft.frames import body_from_control
    from alloc.aircraft.trim import aero_forces_moments, default_aero_model
    from alloc.controllability.disturbance import _channel_values

    plant = __import__("alloc.aircraft", fromlist=["load_plant"]).load_plant("evtol8")
    phi, theta = np.radians([src["phi_deg"]]), np.radians([src["theta_deg"]])
    v_b = np.einsum("nij,nj->ni", body_from_control(phi, theta), np.array([src["v_control_m_s"]]))
    force, moment = aero_forces_moments(plant, default_aero_model(plant), v_b)
    again = _channel_values(plant, force, moment, phi, theta, r.channels)[0]
    assert_allclose(again, b["point"], rtol=1e-12, atol=1e-12)
    assert src["kind"] in ("trim", "attitude") and abs(src["v_control_m_s"][0]) == 8.0
    # the binding facet is tight at s * (point + corner) and violated just beyond it
    p = np.array(b["point"]) + np.array(b["maneuver_corner"])
    n, off = np.array(b["normal"]), b["offset"]
    assert_allclose(n @ (ex["required_scale"] * p), off, rtol=1e-12)
    assert r.ams.contains(r.ams.origin + ex["required_scale"] * p)
    assert not r.ams.contains(r.ams.origin + (ex["required_scale"] + 1e-9) * p, tol=0.0)
    wd = data["worst_direction"]
    assert wd["margin"] < 0 and set(wd["direction"]) == set(r.channels)
    assert wd["margin"] <= r.min_margin


# -------------------------------------------------------------------------------------- the command
def test_rms_command_writes_report_figure_and_studies(tmp_path, capsys):
    out = tmp_path / "rms"
    assert main(["rms", "--n-attitude", "3", "3", "--no-directional", "--out", str(out)]) == 0
    data = json.loads((out / "rms.json").read_text())
    assert data["directional_controllable"] is None and "not computed" in data["verdicts"]["directional_controllable"]["reason"]
    arrays = np.load(out / "rms.npz")
    assert data["n_directions"] == 3456 == arrays["margin"].size
    assert data["min_margin"] == pytest.approx(float(arrays["margin"].min()))
    assert set(arrays.files) >= {"directions", "a_disturbance", "a_maneuver", "a_required", "a_attainable", "margin", "B", "u_min", "u_max", "origin"}
    assert (out / "rms_sets.png").stat().st_size > 20_000
    assert main(["rms", "--study", "attitude", "--channels", "n_z", "p_dot", "r_dot", "--out", str(out), "--quiet"]) == 0
    md = (out / "rms_study_attitude.md").read_text()
    assert md.count("\n") == 2 + 6
    assert main(["rms", "--n-beta", "12", "24", "--out", str(out)]) == 2
    assert "n_beta must be 3 positive integers" in capsys.readouterr().err
