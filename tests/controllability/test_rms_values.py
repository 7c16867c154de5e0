"""RMS results: plane sections, traced points, failed trims and the JSON report, by value.

The plant is quad4 with a reference geometry and a one-coefficient aerodynamic
model (as in test_disturbance_values.py), on the 8 corners of the ±(8, 8, 3) m/s
envelope, so every number here can be written down.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from alloc import boundary_scale
from alloc.aircraft import load_plant
from alloc.aircraft.plant import Aero
from alloc.controllability.containment import exact_containment
from alloc.controllability.requirements import Requirements
from alloc.controllability.rms import analyse, maneuver_scale, plane_sections
from alloc.errors import InputError

PLANT = replace(load_plant("quad4"), aero=Aero(0.1, 0.8, 0.25, None, None, None, None, ()))
REQ = Requirements(velocity_counts=(2, 2, 2), n_phi=2, n_theta=2, overshoot_phi_rad=0.0, overshoot_theta_rad=0.0,
                   n_beta=(6, 6, 12))


class Coefficient:
    """One constant coefficient (index 0..5 of C_X, C_Y, C_Z, C_l, C_m, C_n)."""

    def __init__(self, index, value):
        self.index, self.value = index, value

    def coefficients(self, alpha_rad, beta_rad):
        out = np.zeros((np.asarray(alpha_rad).size, 6))
        out[:, self.index] = self.value
        return out


class LiftWhenClimbing:
    """C_Z = -3 (25.2 N up, more than the 14.7 N weight) where the air comes from above (α < 0), else nothing:
    the envelope corners with w_C = -3 m/s need a negative thrust, the others trim level."""

    def coefficients(self, alpha_rad, beta_rad):
        a = np.atleast_1d(np.asarray(alpha_rad, float))
        out = np.zeros((a.size, 6))
        out[:, 2] = np.where(a < 0, -3.0, 0.0)
        return out


@pytest.fixture
def rolling():
    """C_l = 0.2: every non-hover point needs ṗ = -89.5067 rad/s²; the trim is level.

    Built for each test (0.05 s), so each test itself calls the code it judges (which mutation testing,
    mapping tests to the functions they call, relies on)."""
    return analyse(PLANT, REQ, aero=Coefficient(3, 0.2))


def test_plane_sections_cut_every_channel_pair_at_known_angles(rolling):
    """Six pairs; in pair (i, j) direction t is (s_i cos θ_t, s_j sin θ_t) normalised, θ_t = 2π t / n (end point
    excluded), and each scale equals the set's own ray scale along that direction embedded in 4-D."""
    req = rolling.requirements
    secs = plane_sections(rolling, 8)
    assert [s["pair"] for s in secs] == [("n_z", "p_dot"), ("n_z", "q_dot"), ("n_z", "r_dot"), ("p_dot", "q_dot"),
                                         ("p_dot", "r_dot"), ("q_dot", "r_dot")]
    theta = 2 * np.pi * np.arange(8) / 8
    for sec, (i, j) in zip(secs, [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]):
        si, sj = req.scales[rolling.channels[i]], req.scales[rolling.channels[j]]
        raw = np.column_stack([si * np.cos(theta), sj * np.sin(theta)])
        want = raw / np.linalg.norm(raw, axis=1)[:, None]
        assert_allclose(sec["directions"], want, rtol=1e-14, atol=1e-15)
        d = np.zeros((8, 4))
        d[:, i], d[:, j] = want[:, 0], want[:, 1]
        assert_allclose(sec["a_attainable"], boundary_scale(rolling.ams, d), rtol=1e-14)
        assert_allclose(sec["a_maneuver"], maneuver_scale(d, [req.maneuver[c] for c in rolling.channels]), rtol=1e-14)
        assert_allclose(sec["a_disturbance"], rolling.disturbance.hull.ray_scale(d), rtol=1e-14)
    assert len(plane_sections(rolling)[0]["directions"]) == 360
    # the ṗ-ṙ plane at θ = π (pure -ṗ): the disturbance reaches the rolling moment's 89.5067 rad/s²
    assert secs[4]["a_disturbance"][4] == pytest.approx(89.50666666666668, rel=1e-12)
    assert secs[4]["a_disturbance"][0] == 0.0


def test_describe_traces_a_point_to_its_airspeed_and_attitude(rolling):
    dist = rolling.disturbance
    hover = dist.describe(0)
    assert hover["index"] == 0 and hover["kind"] == "hover" and hover["point"] == [0.0, 0.0, 0.0, 0.0]
    assert hover["v_control_m_s"] == [0.0, 0.0, 0.0] and hover["phi_deg"] == 0.0 and hover["theta_deg"] == 0.0
    first_trim = dist.describe(1)
    assert first_trim["kind"] == "trim" and first_trim["phi_deg"] == 0.0 and first_trim["theta_deg"] == 0.0
    assert first_trim["v_control_m_s"] == dist.trim.v_control[0].tolist()
    assert first_trim["point"] == pytest.approx([0.0, -89.50666666666668, 0.0, 0.0], rel=1e-12)
    last = dist.describe(dist.points.shape[0] - 1)
    assert last["kind"] == "attitude" and last["phi_deg"] == pytest.approx(20.0) and last["theta_deg"] == pytest.approx(20.0)
    n = dist.points.shape[0]
    for bad in (n, -1):
        with pytest.raises(InputError, match=rf"^index must be in \[0, {n}\); got {bad}$"):
            dist.describe(bad)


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
        "(every disturbance with every maneuver, Minkowski sum); controllable: required_scale >= 1")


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
    assert out["worst_direction"] == rolling.worst_direction.to_dict(channels=rolling.channels)
    assert out["worst_directions"] == rolling.worst(10) and len(out["worst_directions"]) == 10
    assert out["units"] == "directions and accelerations in SI: n_z in 1 (deviation from hover), rates in rad/s^2"
    worst = rolling.worst(3)
    order = np.argsort(rolling.margin, kind="stable")[:3]
    assert [w["index"] for w in worst] == order.tolist()
    assert worst[0]["margin"] == float(rolling.margin[order[0]]) == rolling.min_margin
    assert worst[0]["a_required"] == pytest.approx(worst[0]["a_disturbance"] + worst[0]["a_maneuver"], rel=1e-15)
    assert set(worst[0]["direction"]) == {"n_z", "p_dot", "q_dot", "r_dot"}


# ------------------------------------------------------------------------- studies
def test_direction_study_rows_share_one_disturbance_set_and_use_the_grid():
    """Each row is the grid of its counts (4 x 4 x 8 = 128, 6 x 6 x 12 = 432 directions) even from a uniform base
    requirement, all rows on the same disturbance set; the map runs the rows and progress is called per row."""
    from alloc.controllability.rms import attitude_study, direction_study

    base = REQ.with_(directions="uniform", n_uniform=50)
    calls = []
    rows = direction_study(PLANT, base, ((4, 4, 8), (6, 6, 12)), progress=calls.append)
    assert [c for c, _ in rows] == [(4, 4, 8), (6, 6, 12)] and calls == [1, 1]
    assert [r.n_directions for _, r in rows] == [128, 432] and all(r.direction_kind == "grid" for _, r in rows)
    assert rows[0][1].disturbance is rows[1][1].disturbance
    used = []

    def recording_map(fn, items):
        used.append(len(items))
        return [fn(x) for x in items]

    again = direction_study(PLANT, base, ((4, 4, 8),), map=recording_map)
    assert used == [1] and np.array_equal(again[0][1].margin, rows[0][1].margin)
    att = attitude_study(PLANT, REQ, (2, 3), map=recording_map)
    assert used == [1, 2]
    assert [(r.requirements.n_phi, r.requirements.n_theta) for _, r in att] == [(2, 2), (3, 3)]
    assert [r.disturbance.points.shape[0] for _, r in att] == [1 + 8 + 8 * 4, 1 + 8 + 8 * 9]
    calls.clear()
    attitude_study(PLANT, REQ, (2,), progress=calls.append)
    assert calls == [1]


def test_uniform_scaled_directions_are_the_seeded_uniform_draw_stretched_by_the_scales():
    from alloc.controllability.rms import uniform_scaled_directions
    from alloc.geometry.directions import uniform_directions

    s = [2, 17, 17, 2]
    d = uniform_scaled_directions(s, 100, seed=5)
    raw = uniform_directions(100, 4, seed=5) * np.array(s, float)
    assert_allclose(d, raw / np.linalg.norm(raw, axis=1)[:, None], rtol=1e-15)
    assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-15)
    assert not np.allclose(uniform_scaled_directions(s, 100, seed=6), d)


def test_worst_lists_ten_by_default_with_every_part(rolling):
    worst = rolling.worst()
    assert len(worst) == 10
    i = worst[0]["index"]
    assert worst[0]["a_attainable"] == float(rolling.a_attainable[i])
    assert worst[0]["a_disturbance"] == float(rolling.a_disturbance[i]) and worst[0]["a_maneuver"] == float(rolling.a_maneuver[i])
    assert worst[0]["direction"] == dict(zip(rolling.channels, rolling.directions[i].tolist()))


# ------------------------------------------------------------------ analyse and its parts
def test_an_ellipsoid_envelope_projects_the_corners_onto_it():
    """Counts (2, 2, 2) on the ellipsoid of semi-axes (8, 8, 3): the corners (±1, ±1, ±1)/√3 times the semi-axes,
    |V|² = 137/3, so the rolling moment (and ṗ = -89.5067 rad/s² at |V|² = 137) is a third as large."""
    req = REQ.with_(envelope="ellipsoid")
    res = analyse(PLANT, req, aero=Coefficient(3, 0.2))
    v = res.disturbance.trim.v_control
    assert v.shape == (8, 3)
    assert_allclose(np.abs(v), np.tile([8.0, 8.0, 3.0], (8, 1)) / math.sqrt(3.0), rtol=1e-15)
    assert_allclose(res.disturbance.points[1:, 1], -89.50666666666668 / 3.0, rtol=1e-12)


def test_analyse_reuses_a_given_disturbance_set_and_applies_the_tilts():
    """A given disturbance set is used as it is (not recomputed); tilts change the effectiveness matrix; the
    wall times are reported per stage, each within the call's own duration."""
    import time

    from alloc.aircraft import effectiveness_matrix

    first = analyse(PLANT, REQ, aero=Coefficient(3, 0.2))
    again = analyse(PLANT, REQ, disturbance=first.disturbance)
    assert again.disturbance is first.disturbance and np.array_equal(again.margin, first.margin)
    assert set(again.seconds) == {"directions", "ams", "a_disturbance", "a_maneuver", "a_attainable"}
    tilts = np.radians([5.0, 5.0, 5.0, 5.0])
    t0 = time.perf_counter()
    tilted = analyse(PLANT, REQ, tilts=tilts, aero=Coefficient(3, 0.2))
    elapsed = time.perf_counter() - t0
    assert_allclose(tilted.ams.B, effectiveness_matrix(PLANT, tilts), rtol=1e-15)
    assert not np.allclose(tilted.ams.B, first.ams.B)
    assert set(tilted.seconds) == {"trim", "disturbance_points", "hull", "directions", "ams", "a_disturbance",
                                   "a_maneuver", "a_attainable"}
    assert all(0.0 <= t <= elapsed for t in tilted.seconds.values())
    assert set(tilted.disturbance.seconds) == {"trim", "disturbance_points", "hull"}


def test_uniform_query_directions_follow_the_requirement_seed():
    from alloc.controllability.rms import query_directions, uniform_scaled_directions

    req = REQ.with_(directions="uniform", n_uniform=64, seed=9)
    d = query_directions(req)
    assert np.array_equal(d, query_directions(req))
    assert np.array_equal(d, uniform_scaled_directions([req.scales[c] for c in req.channels], 64, 9))


def test_worst_keeps_equal_margins_in_direction_order(rolling):
    """Ties are listed by direction index (a stable sort), so the report does not depend on the sort's internals."""
    tied = replace(rolling, margin=np.tile([0.0, 1.0], rolling.n_directions // 2))
    assert [w["index"] for w in tied.worst(12)] == list(range(0, 24, 2))
    assert rolling.to_dict()["seconds"] == rolling.seconds
