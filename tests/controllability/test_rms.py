"""Required moment sets: directions, maneuver cuboid, disturbance hull, margins, studies, command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import linprog

from alloc import boundary_scale
from alloc.aircraft import load_plant
from alloc.cli import main
from alloc.errors import DataFileError, InputError
from alloc.controllability.requirements import Requirements, load_requirements
from alloc.controllability.rms import (
    _evaluate,
    analyse,
    attitude_bounds,
    attitude_study,
    direction_study,
    maneuver_scale,
    plane_sections,
    spherical_directions,
)

EVTOL = load_plant("evtol8")


@pytest.fixture(scope="module")
def result():
    return analyse(EVTOL)


def test_attitude_bounds_equations_11_to_14():
    lo, hi = attitude_bounds(np.radians([0.0, 18.0, -22.0]), (math.radians(-20), math.radians(20)), math.radians(5))
    assert_allclose(np.degrees(lo), [-20.0, -20.0, -27.0])
    assert_allclose(np.degrees(hi), [20.0, 23.0, 20.0])


def test_spherical_directions_equations_20_to_24():
    scales = [2.0, 17.0, 17.0, 2.0]
    d = spherical_directions(scales, (12, 12, 24))
    assert d.shape == (3456, 4)
    assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-15)
    assert_allclose(d[0], [1.0, 0.0, 0.0, 0.0], atol=1e-15)  # β1 = 0: the n_z pole
    b1, b2, b3 = np.pi / 3, np.pi / 4, np.pi / 6
    raw = np.array([2 * np.cos(b1), 17 * np.sin(b1) * np.cos(b2), 17 * np.sin(b1) * np.sin(b2) * np.cos(b3), 2 * np.sin(b1) * np.sin(b2) * np.sin(b3)])
    d3 = spherical_directions(scales, (7, 5, 12))  # β1 = π/3 is index 2 of 7, β2 = π/4 index 1 of 5, β3 = π/6 index 1 of 12
    assert_allclose(d3[(2 * 5 + 1) * 12 + 1], raw / np.linalg.norm(raw), rtol=1e-14)
    d3c = spherical_directions([1.0, 1.0, 1.0], (12, 24))
    assert d3c.shape == (288, 3)
    with pytest.raises(InputError, match=r"counts must have 3 entries for 4 channels"):
        spherical_directions(scales, (12, 24))


def test_maneuver_scale_equation_29_against_brute_force():
    """a_M d lies on the cuboid's boundary: inside for (1 - 1e-12) a_M, outside for (1 + 1e-9) a_M."""
    limits = np.array([0.3, 1.5, 1.5, 0.5])
    d = np.random.default_rng(1).standard_normal((2000, 4))
    a = maneuver_scale(d, limits)
    inside = np.all(np.abs((1 - 1e-12) * a[:, None] * d) <= limits, axis=1)
    outside = np.any(np.abs((1 + 1e-9) * a[:, None] * d) > limits, axis=1)
    assert inside.all() and outside.all()
    # against the cuboid as an attainable set of a box (B = I): the same ray scale
    from alloc import AttainableMomentSet

    box = AttainableMomentSet(np.eye(4), -limits, limits)
    assert_allclose(a, boundary_scale(box, d), rtol=1e-13)


def test_disturbance_hull_scale_matches_an_lp_over_its_points(result):
    """max λ with λ d a convex combination of the disturbance points, for a few directions."""
    pts = result.disturbance.points
    n = pts.shape[0]
    for i in range(0, result.n_directions, 577):
        d = result.directions[i]
        A = np.zeros((5, n + 1))
        A[:4, :n], A[:4, n], A[4, :n] = pts.T, -d, 1.0
        lp = linprog(np.r_[np.zeros(n), -1.0], A_eq=A, b_eq=[0, 0, 0, 0, 1], bounds=[(0, None)] * (n + 1), method="highs")
        assert lp.status == 0
        assert result.a_disturbance[i] == pytest.approx(-lp.fun, rel=1e-7)


def test_attainable_part_matches_lp_and_metrics_are_recomputable(result):
    pick = np.arange(0, result.n_directions, 97)
    assert_allclose(result.a_attainable[pick], boundary_scale(result.ams, result.directions[pick], method="lp:highs"), rtol=1e-9)
    assert_allclose(result.a_required, result.a_disturbance + result.a_maneuver, rtol=0)
    m = (result.a_attainable - result.a_required) / result.a_attainable
    assert_allclose(result.margin, m, rtol=1e-15)
    assert result.mean_margin == pytest.approx(np.mean(m))
    assert result.min_margin == pytest.approx(np.min(m))
    assert result.failure_percent == pytest.approx(100 * np.mean(m < 0))
    assert result.grid_controllable == bool(np.min(result.a_attainable - result.a_required) >= 0)
    assert result.controllable == (result.exact.required_scale >= 1.0)
    worst = result.worst(5)
    assert [w["margin"] for w in worst] == sorted(w["margin"] for w in worst)
    assert worst[0]["margin"] == pytest.approx(result.min_margin)


def test_hover_point_is_in_the_disturbance_set_and_points_are_traceable(result):
    dist = result.disturbance
    assert_allclose(dist.points[0], 0.0)
    n_trim = int(np.count_nonzero(dist.trim.converged))
    assert dist.points.shape[0] == 1 + n_trim + n_trim * 100
    # the trim points themselves: zero extra thrust demand in the hull's n_z within the aero lift changes
    assert np.all(result.a_disturbance >= 0)


def test_plant_without_aerodynamics_needs_only_the_tilt_thrust():
    """No aerodynamics: no moment disturbance; holding height at a tilted attitude needs
    n_z = 1/(cos Θ cos Φ) (eq. 17); with no attitude deviation the disturbance set is the hover point."""
    quad = load_plant("quad4")
    req = Requirements(n_phi=3, n_theta=3)
    res = analyse(quad, req)
    pts = res.disturbance.points
    assert np.all(pts[:, 1:] == 0.0)
    worst = math.radians(20.0)
    assert_allclose(pts[:, 0].max(), 1 / math.cos(worst) ** 2 - 1, rtol=1e-12)
    up = res.directions[:, 0] > 0
    assert np.all(res.a_disturbance[~up] == 0.0)
    level = analyse(quad, req.with_(phi_range_rad=(0.0, 0.0), theta_range_rad=(0.0, 0.0), overshoot_phi_rad=0.0, overshoot_theta_rad=0.0))
    assert np.all(level.a_disturbance == 0.0)
    assert_allclose(level.a_required, level.a_maneuver)


def test_mirror_symmetric_vehicle_gives_mirror_symmetric_margins(result):
    """evtol8 is left-right symmetric: (n_z, p, q, r) and (n_z, -p, q, -r) have the same margins."""
    d = np.random.default_rng(3).standard_normal((300, 4)) * [2.0, 17.0, 17.0, 2.0]
    d /= np.linalg.norm(d, axis=1)[:, None]
    mirror = d * [1, -1, 1, -1]
    a = _evaluate(d, result.disturbance, result.ams, result.requirements)
    b = _evaluate(mirror, result.disturbance, result.ams, result.requirements)
    for x, y in zip(a[:3], b[:3]):
        assert_allclose(x, y, rtol=1e-7)


def test_impossible_requirement_shows_as_failures():
    req = Requirements(n_phi=3, n_theta=3, maneuver={"n_z": 3.0, "p_dot": 1.5, "q_dot": 1.5, "r_dot": 0.5})  # 3 g up and down
    res = analyse(EVTOL, req)
    assert res.failure_percent > 10 and not res.controllable and res.min_margin < 0


class UpwardPull:
    """An aerodynamic model whose lift exceeds the weight: trim needs negative thrust."""

    def coefficients(self, alpha_rad, beta_rad):
        out = np.zeros((np.asarray(alpha_rad).size, 6))
        out[:, 2] = -30.0
        return out


def test_failed_trims_are_reported_not_dropped_silently():
    res = analyse(EVTOL, Requirements(n_phi=2, n_theta=2), aero=UpwardPull())
    tr = res.disturbance.trim
    assert tr.status.size == 98
    assert np.any(tr.status == "negative_thrust")
    n_ok = int(np.count_nonzero(tr.converged))
    assert res.disturbance.points.shape[0] == 1 + n_ok * 5


def test_uniform_directions_and_three_channels():
    req = Requirements(channels=("n_z", "p_dot", "r_dot"), directions="uniform", n_uniform=500, n_phi=3, n_theta=3)
    res = analyse(EVTOL, req)
    assert res.directions.shape == (500, 3) and res.direction_kind == "uniform"
    assert res.ams.k == 3
    grid = analyse(EVTOL, req.with_(directions="grid"))
    assert grid.n_directions == 12 * 24


def test_plane_sections_are_in_plane(result):
    """Each section's directions are unit vectors of its channel pair, and its scales are the full-space ones there:
    a_AMS by an LP, a_M by the closed form of eq. 29."""
    from alloc import boundary_scale

    secs = plane_sections(result, 90)
    assert len(secs) == 6
    req = result.requirements
    for sec in secs:
        assert sec["directions"].shape == (90, 2)
        np.testing.assert_allclose(np.linalg.norm(sec["directions"], axis=1), 1.0, rtol=1e-15)
        i, j = (result.channels.index(c) for c in sec["pair"])
        d = np.zeros((90, len(result.channels)))
        d[:, i], d[:, j] = sec["directions"][:, 0], sec["directions"][:, 1]
        np.testing.assert_allclose(sec["a_attainable"], boundary_scale(result.ams, d, method="lp:highs"), rtol=1e-9)
        limits = np.array([req.maneuver[c] for c in result.channels])
        with np.errstate(divide="ignore"):
            closed = 1.0 / np.max(np.abs(d) / limits, axis=1)
        np.testing.assert_allclose(sec["a_maneuver"], closed, rtol=1e-14)
        assert np.all(sec["a_attainable"] > 0)


def test_direction_study_counts_and_more_attitudes_only_shrink_margins():
    req = Requirements(n_phi=4, n_theta=4)
    rows = direction_study(EVTOL, req, ((6, 6, 12), (12, 12, 24)))
    assert [r.n_directions for _, r in rows] == [432, 3456]
    rows2 = attitude_study(EVTOL, req, (2, 5))
    # more attitudes can only grow the disturbance hull, so the margins can only shrink
    assert np.all(rows2[1][1].margin <= rows2[0][1].margin + 1e-12)


def test_requirements_file_and_errors(tmp_path):
    paper = load_requirements("data/requirements/paper.toml")
    assert paper.beta_counts == (12, 12, 24) and paper.maneuver == Requirements().maneuver
    bad = tmp_path / "r.toml"
    bad.write_text("[attitude]\nn_phy = 3\n")
    with pytest.raises(DataFileError, match=r"attitude.n_phy is not a known key"):
        load_requirements(bad)
    with pytest.raises(InputError, match=r"n_beta must be 3 positive integers for 4 channels"):
        Requirements(n_beta=(12, 24))
    with pytest.raises(InputError, match=r"maneuver must be positive; p_dot is -1"):
        Requirements(maneuver={"n_z": 0.3, "p_dot": -1.0, "q_dot": 1.0, "r_dot": 1.0})


def test_rms_command_writes_report_figure_and_studies(tmp_path, capsys):
    out = tmp_path / "rms"
    assert main(["rms", "--n-attitude", "3", "3", "--out", str(out)]) == 0
    data = json.loads((out / "rms.json").read_text())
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
