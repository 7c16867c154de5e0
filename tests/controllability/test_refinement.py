"""Adaptive refinement of the disturbance grids (alloc.controllability.refinement).

Every scale is checked by code that does not share the refinement's path:
support functions and containment scales recomputed with plain numpy
(``min_j b_j / max_p n_j . p``), the disturbance points of the requirements'
grid against :func:`disturbance_points`, the final scales against a
brute-force 13³ × 30² grid and against dense random samples around the
binding case, and a plant without aerodynamics against the closed form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_message

from alloc.aircraft import load_plant
from alloc.aircraft.rotors import hover_ams
from alloc.controllability.disturbance import disturbance_points
from alloc.controllability.refinement import disturbance_at, refine_disturbance
from alloc.controllability.requirements import Requirements
from alloc.errors import InputError

#: Relative tolerance of two evaluations of the same scale by different code (a few ulps of a ratio of sums of 4 products).
SAME_RTOL = 1e-12


def _scales(ams, points: np.ndarray, widths: np.ndarray) -> tuple[float, float]:
    """Both containment scales by brute force: every facet, every point, no chunks, no tie rules."""
    h_d = np.max(points @ ams.normals.T, axis=0)
    h_m = np.abs(ams.normals) @ widths
    b = ams.offsets
    d = np.min(np.where(h_d > 0, b / np.where(h_d > 0, h_d, 1.0), np.inf))
    r = np.min(b / (np.maximum(h_d, 0.0) + h_m))
    return float(d), float(r)


@pytest.fixture(scope="module")
def evtol8():
    plant = load_plant("evtol8")
    req = Requirements()
    ams = hover_ams(plant, channels=req.channels)
    widths = np.array([req.maneuver[c] for c in req.channels])
    return plant, req, ams, widths, refine_disturbance(plant, req, ams=ams)


def test_step_zero_is_the_requirements_grid(evtol8):
    plant, req, ams, widths, _ = evtol8
    start = refine_disturbance(plant, req, ams=ams, max_steps=0)
    ref = disturbance_points(plant, req)
    assert start.points.shape == ref.points.shape == (9899, 4)
    # same points, in the same order (trim points go through lo + s (hi - lo): a few ulps)
    np.testing.assert_allclose(start.points, ref.points, rtol=0, atol=1e-12 * np.max(np.abs(ref.points)))
    d, r = _scales(ams, ref.points, widths)
    assert start.steps[0].disturbance_scale == pytest.approx(d, rel=SAME_RTOL)
    assert start.steps[0].required_scale == pytest.approx(r, rel=SAME_RTOL)
    assert start.steps[0].disturbance_scale == pytest.approx(0.8285246432591854, rel=1e-9)  # the published grid numbers
    assert start.steps[0].required_scale == pytest.approx(0.5913887261291905, rel=1e-9)
    assert start.stop_reason == "max_steps" and not start.converged and len(start.steps) == 1


def test_sequence_never_grows_and_converges(evtol8):
    _, _, ams, widths, res = evtol8
    assert res.converged and res.stop_reason == "converged" and res.n_failed_trims == 0
    d = [s.disturbance_scale for s in res.steps]
    r = [s.required_scale for s in res.steps]
    n = [s.n_points for s in res.steps]
    assert all(b <= a for a, b in zip(d, d[1:])) and all(b <= a for a, b in zip(r, r[1:]))  # supersets: never larger
    assert all(b == a + s.n_added for a, b, s in zip(n, n[1:], res.steps))
    last = [abs(a - b) / a for a, b in zip(d[-3:], d[-2:])] + [abs(a - b) / a for a, b in zip(r[-3:], r[-2:])]
    assert max(last) < res.rtol  # the stopping rule: patience 2 steps below rtol
    # the final scales, recomputed by brute force from the final points
    fd, fr = _scales(ams, res.points, widths)
    assert res.disturbance_scale == pytest.approx(fd, rel=SAME_RTOL)
    assert res.required_scale == pytest.approx(fr, rel=SAME_RTOL)
    assert res.steps[-1].n_points == res.points.shape[0] < 20_000


def test_final_points_are_disturbance_points(evtol8):
    plant, req, _, _, res = evtol8
    rng = np.random.default_rng(3)
    pick = rng.choice(np.arange(9899, res.points.shape[0]), 50, replace=False)  # added points
    v = res.v_control[pick]
    # recompute each from its airspeed and attitude alone: the attitude fractions from a fresh trim
    from alloc.aircraft.trim import trim
    from alloc.controllability.disturbance import attitude_bounds

    tr = trim(plant, v)
    p_lo, p_hi = attitude_bounds(tr.phi, req.phi_range_rad, req.overshoot_phi_rad)
    t_lo, t_hi = attitude_bounds(tr.theta, req.theta_range_rad, req.overshoot_theta_rad)
    s_phi = (res.phi_rad[pick] - p_lo) / (p_hi - p_lo)
    s_th = (res.theta_rad[pick] - t_lo) / (t_hi - t_lo)
    assert np.all((s_phi > -1e-12) & (s_phi < 1 + 1e-12) & (s_th > -1e-12) & (s_th < 1 + 1e-12))  # inside the attitude box
    pts, ok, _, _ = disturbance_at(plant, req, v, np.clip(s_phi, 0, 1), np.clip(s_th, 0, 1))
    assert ok.all()
    np.testing.assert_allclose(pts, res.points[pick], rtol=0, atol=1e-9 * np.max(np.abs(res.points)))
    lim = np.array(req.velocity_limits_m_s)
    assert np.allclose(np.max(np.abs(v) / lim, axis=1), 1.0, rtol=0, atol=1e-12)  # on the envelope's boundary


def test_refinement_beats_the_brute_force_fine_grid(evtol8):
    """13³ × 30² (780,267 points) gives 0.827984 / 0.591113; the refinement, with ~11,000 points, is at least as tight,
    and the fine grid's points do not lower the refined scales by more than 1e-6 (nothing the refinement missed)."""
    plant, req, ams, widths, res = evtol8
    fine = disturbance_points(plant, req.with_(velocity_counts=(13, 13, 13), n_phi=30, n_theta=30))
    fd, fr = _scales(ams, fine.points, widths)
    assert fd == pytest.approx(0.827984, abs=1e-6) and fr == pytest.approx(0.591113, abs=1e-6)
    coarse = res.steps[0]
    assert res.disturbance_scale <= fd <= coarse.disturbance_scale
    assert res.required_scale <= fr <= coarse.required_scale
    ud, ur = _scales(ams, np.vstack([res.points, fine.points]), widths)
    assert ud >= res.disturbance_scale * (1 - 1e-6) and ur >= res.required_scale * (1 - 1e-6)


def test_dense_samples_around_the_binding_case_do_not_lower_the_scales(evtol8):
    """40,000 random airspeeds on the binding corner's faces and attitudes within ±2° of the binding attitude."""
    plant, req, ams, widths, res = evtol8
    case = res.steps[-1].required_case
    v0 = np.array(case["v_control_m_s"])
    lim = np.array(req.velocity_limits_m_s)
    rng = np.random.default_rng(7)
    n = 40_000
    y = np.clip(v0 / lim + rng.uniform(-0.1, 0.1, (n, 3)), -1, 1)
    y /= np.max(np.abs(y), axis=1)[:, None]
    from alloc.aircraft.trim import trim
    from alloc.controllability.disturbance import attitude_bounds

    tr = trim(plant, y * lim)
    p_lo, p_hi = attitude_bounds(tr.phi, req.phi_range_rad, req.overshoot_phi_rad)
    t_lo, t_hi = attitude_bounds(tr.theta, req.theta_range_rad, req.overshoot_theta_rad)
    phi = math.radians(case["phi_deg"]) + rng.uniform(-1, 1, n) * math.radians(2)
    theta = math.radians(case["theta_deg"]) + rng.uniform(-1, 1, n) * math.radians(2)
    s_phi = np.clip((phi - p_lo) / (p_hi - p_lo), 0, 1)
    s_th = np.clip((theta - t_lo) / (t_hi - t_lo), 0, 1)
    pts, ok, _, _ = disturbance_at(plant, req, y * lim, s_phi, s_th)
    ud, ur = _scales(ams, np.vstack([res.points, pts[ok]]), widths)
    assert ok.all()
    assert ud >= res.disturbance_scale * (1 - 1e-6) and ur >= res.required_scale * (1 - 1e-6)


def test_no_aero_plant_matches_the_closed_form():
    """quad4 has no aerodynamics: trim is level, D is the segment from hover to Δn_z = 1/cos²(20°) - 1 (the attitude box's
    corners, grid points), so the refinement adds nothing that changes the scales and both equal the closed form."""
    plant = load_plant("quad4")
    req = Requirements()
    ams = hover_ams(plant, channels=req.channels)
    widths = np.array([req.maneuver[c] for c in req.channels])
    res = refine_disturbance(plant, req, ams=ams)
    dnz = 1 / math.cos(math.radians(20)) ** 2 - 1
    up = ams.normals[:, 0] > 0
    a_up = float(np.min(ams.offsets[up] / ams.normals[up, 0]))  # ray along +n_z
    assert res.steps[0].disturbance_scale == pytest.approx(a_up / dnz, rel=1e-12)
    r = float(np.min(ams.offsets / (np.maximum(ams.normals[:, 0], 0) * dnz + np.abs(ams.normals) @ widths)))
    assert res.steps[0].required_scale == pytest.approx(r, rel=1e-12)
    assert res.converged
    assert res.disturbance_scale == pytest.approx(res.steps[0].disturbance_scale, rel=1e-12)
    assert res.required_scale == pytest.approx(res.steps[0].required_scale, rel=1e-12)
    assert np.max(np.abs(res.points[:, 1:])) <= 1e-12  # no moments without aerodynamics


def test_to_dict_and_repr(evtol8):
    res = evtol8[4]
    out = res.to_dict()
    assert out["converged"] is True and out["n_points"] == res.points.shape[0] and len(out["steps"]) == len(res.steps)
    assert out["steps"][0]["required_scale"] == res.steps[0].required_scale
    assert set(out["steps"][-1]["required_case"]) >= {"facet", "tied_facets", "v_control_m_s", "phi_deg", "theta_deg"}
    assert "upper" in out["bound"]
    assert "converged" in repr(res) and "0.591389" in repr(res)


@pytest.mark.parametrize(("kwargs", "parts"), [
    ({"rtol": 0.0}, ("rtol", "(0, 1)", "0.0")),
    ({"patience": 0}, ("patience", "positive integer", "0")),
    ({"per_facet": 1.5}, ("per_facet", "positive integer", "1.5")),
    ({"max_steps": -1}, ("max_steps", "non-negative integer", "-1")),
    ({"max_points": True}, ("max_points", "positive integer", "True")),
    ({"ams": "x"}, ("ams", "AttainableMomentSet", "str")),
])
def test_refine_refuses_bad_arguments(kwargs, parts):
    with pytest.raises(InputError) as info:
        refine_disturbance(load_plant("quad4"), **kwargs)
    assert_message(info, *parts)


def test_disturbance_at_refuses_bad_arguments():
    plant = load_plant("quad4")
    with pytest.raises(InputError, match=r"s_phi must lie in \[0, 1\]; s_phi\[1\] is 1.5"):
        disturbance_at(plant, Requirements(), np.ones((2, 3)), [0.0, 1.5], [0.0, 0.0])
    with pytest.raises(InputError, match="req must be a Requirements; got dict"):
        disturbance_at(plant, {}, np.ones((2, 3)), [0.0, 0.5], [0.0, 0.0])
    with pytest.raises(InputError, match="ams must have 3 channels"):
        refine_disturbance(plant, Requirements(channels=("n_z", "p_dot", "r_dot")), ams=hover_ams(plant))


def test_default_result_is_within_rtol_of_a_thousand_times_tighter_refinement(evtol8):
    """rtol 1e-9 (14 steps) reaches 0.8279726007 / 0.5911074126; the default (rtol 1e-6) stops above it by < 1e-6 relative."""
    plant, req, ams, _, res = evtol8
    tight = refine_disturbance(plant, req, ams=ams, rtol=1e-9, patience=3)
    assert tight.converged
    for got, best in ((res.disturbance_scale, tight.disturbance_scale), (res.required_scale, tight.required_scale)):
        assert best <= got <= best * (1 + 1e-6)
    assert tight.disturbance_scale == pytest.approx(0.8279726007, abs=1e-9)
    assert tight.required_scale == pytest.approx(0.5911074126, abs=1e-9)


def test_ellipsoid_envelope_refinement_beats_its_fine_grid(evtol8):
    """On the ellipsoidal envelope the binding case is off the grid (v ≈ (-0.47, -7.98, 0.15) m/s): 13³ × 30² gives
    1.591214 / 0.898940, the refinement 1.586162 / 0.897325, and the fine grid's points do not lower it."""
    plant, _, ams, widths, _ = evtol8
    req = Requirements(envelope="ellipsoid")
    res = refine_disturbance(plant, req, ams=ams)
    assert res.converged
    y = res.v_control[1:] / np.array(req.velocity_limits_m_s)
    np.testing.assert_allclose(np.linalg.norm(y, axis=1), 1.0, rtol=0, atol=1e-12)  # every airspeed on the ellipsoid
    fine = disturbance_points(plant, req.with_(velocity_counts=(13, 13, 13), n_phi=30, n_theta=30))
    fd, fr = _scales(ams, fine.points, widths)
    assert fd == pytest.approx(1.591214, abs=1e-6) and fr == pytest.approx(0.898940, abs=1e-6)
    assert res.disturbance_scale < fd * (1 - 1e-3) and res.required_scale < fr * (1 - 1e-3)
    ud, ur = _scales(ams, np.vstack([res.points, fine.points]), widths)
    assert ud >= res.disturbance_scale * (1 - 1e-6) and ur >= res.required_scale * (1 - 1e-6)


def test_a_point_roll_range_without_overshoot_is_handled():
    """Φ fixed at 0 (range [0, 0], no overshoot, n_phi = 1): quad4's D is the segment to Δn_z = 1/cos(20°) - 1."""
    plant = load_plant("quad4")
    req = Requirements(phi_range_rad=(0.0, 0.0), overshoot_phi_rad=0.0, n_phi=1)
    ams = hover_ams(plant, channels=req.channels)
    res = refine_disturbance(plant, req, ams=ams)
    assert res.converged and np.all(res.phi_rad == 0.0)
    up = ams.normals[:, 0] > 0
    a_up = float(np.min(ams.offsets[up] / ams.normals[up, 0]))
    assert res.disturbance_scale == pytest.approx(a_up / (1 / math.cos(math.radians(20)) - 1), rel=1e-12)


def test_alloc_rms_reports_the_refinement_sequence(tmp_path, capsys):
    """``alloc rms --refine``: every step on the console and in rms.json, the scales falling to the refinement's."""
    import json

    from alloc.cli import main

    out = tmp_path / "r"
    assert main(["rms", "--refine", "--no-directional", "--no-figures", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    data = json.loads((out / "rms.json").read_text())["refinement"]
    steps = data["steps"]
    assert data["converged"] and len(steps) >= 2
    assert steps[0]["required_scale"] == json.loads((out / "rms.json").read_text())["exact"]["required_scale"]
    assert all(b["required_scale"] <= a["required_scale"] for a, b in zip(steps, steps[1:]))
    assert f"required_scale {steps[0]['required_scale']:.6f} -> {data['required_scale']:.6f}" in text
    assert text.count("  step ") == len(steps)
