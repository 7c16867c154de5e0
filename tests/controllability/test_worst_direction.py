"""The margin along any direction and its searched minimum (:mod:`alloc.controllability.worst_direction`).

Every search is checked against dense samples of the margin (10^6 on small cases, 2 x 200,000 on evtol8),
against the bounds exact containment puts on the minimum, and its record against the margin's parts.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import assert_message, random_ams, random_cloud
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet, boundary_scale, uniform_directions
from alloc.controllability.containment import exact_containment
from alloc.controllability.worst_direction import WorstDirection, margin_parts, worst_margin_direction
from alloc.errors import InputError, ShapeError
from alloc.geometry.hull import PointHull


def small_case(k: int, seed: int) -> tuple[AttainableMomentSet, PointHull, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    ams = random_ams(k, k + 3, seed)
    pts = random_cloud(k, 12, seed + 1, spread=0.6)
    return ams, PointHull(pts, np.zeros(k)), rng.uniform(0.05, 0.3, k), rng.uniform(0.5, 3.0, k)


# ---------------------------------------------------------------------- the margin along directions
def test_margin_parts_match_the_ray_solvers():
    ams, hull, w, _ = small_case(3, 50)
    d = uniform_directions(500, 3, seed=1) * [1.0, 5.0, 0.2]
    m, a_d, a_m, a_a = margin_parts(ams, hull, w, d)
    assert_allclose(a_a, boundary_scale(ams, d), rtol=1e-13)
    assert_allclose(a_d, hull.ray_scale(d), rtol=1e-13)
    assert_allclose(a_m, 1.0 / np.max(np.abs(d / w), axis=1), rtol=1e-15)
    assert_allclose(m, (a_a - a_d - a_m) / a_a, rtol=1e-13, atol=1e-15)


# --------------------------------------------------------------------- the searched worst direction
@pytest.mark.parametrize(("k", "seed"), [(2, 60), (2, 61), (2, 62), (3, 63), (3, 64), (3, 65)])
def test_worst_direction_at_least_as_bad_as_a_million_samples(k, seed):
    ams, hull, w, scales = small_case(k, seed)
    if k == 2:
        theta = np.linspace(0.0, 2.0 * np.pi, 1_000_000, endpoint=False)
        d = np.column_stack([np.cos(theta), np.sin(theta)])
    else:
        d = uniform_directions(1_000_000, k, seed=seed)
    sampled = float(margin_parts(ams, hull, w, d)[0].min())
    wd = worst_margin_direction(ams, hull, w, scales, n_start=2000, seed=seed)
    assert wd.margin <= sampled + 1e-9, f"search {wd.margin!r} vs sampled {sampled!r}"
    m, a_d, a_m, a_a = margin_parts(ams, hull, w, wd.direction)
    assert_allclose([wd.margin, wd.a_disturbance, wd.a_maneuver, wd.a_attainable], [m[0], a_d[0], a_m[0], a_a[0]], rtol=1e-12)
    assert_allclose(np.linalg.norm(wd.direction), 1.0, rtol=1e-15)
    assert wd.margin <= wd.start_margin


@pytest.mark.parametrize(("k", "seed"), [(3, 70), (4, 71)])
def test_worst_margin_between_the_containment_bounds(k, seed):
    """1 - 1/required_scale <= min m <= m(binding point's direction) <= 1 - 1/disturbance_scale."""
    ams = random_ams(k, k + 4, seed)
    pts = random_cloud(k, 60, seed, spread=2.5)
    w = np.full(k, 0.2)
    res = exact_containment(ams, pts, w)
    wd = worst_margin_direction(ams, PointHull(pts, np.zeros(k)), w, np.ones(k), n_start=4000, seed=seed)
    along = float(margin_parts(ams, PointHull(pts, np.zeros(k)), w, res.disturbance_binding.point)[0][0])
    assert 1 - 1 / res.required_scale - 1e-12 <= wd.margin <= along + 1e-12
    assert along < 1 - 1 / res.disturbance_scale


def test_worst_direction_n_refine_zero_is_the_best_start():
    ams, hull, w, scales = small_case(3, 80)
    wd = worst_margin_direction(ams, hull, w, scales, n_start=300, n_refine=0, seed=5)
    d = uniform_directions(300, 3, seed=5) * scales
    assert_allclose(wd.margin, margin_parts(ams, hull, w, d)[0].min(), rtol=1e-13)
    assert wd.n_evaluations == 300 and wd.n_starts == 300


def test_worst_direction_flat_ams_is_minus_inf():
    rng = np.random.default_rng(81)
    B = rng.standard_normal((3, 5))
    B[2] = B[0] + B[1]
    ams = AttainableMomentSet(B, -np.ones(5), np.ones(5))
    pts = random_cloud(3, 10, 82)
    wd = worst_margin_direction(ams, PointHull(pts, np.zeros(3)), np.full(3, 0.1), np.ones(3), n_start=100)
    assert wd.margin == -math.inf and wd.a_attainable == 0.0
    out = json.loads(json.dumps(wd.to_dict(), allow_nan=False))
    assert out["margin"] is None


def test_start_spacing_is_the_typical_angle_between_uniform_points():
    """(area of the unit sphere of R^k / n)^(1/(k-1)), capped at 0.5 rad: 4π/1000 → 0.1121 on S², 2π²/10⁴ → 0.1250
    on S³; on the circle 2π/100 = 0.0628 and 2π/10 capped to 0.5."""
    from alloc.controllability.worst_direction import _sphere_spacing

    assert _sphere_spacing(1000, 3) == pytest.approx(math.sqrt(4 * math.pi / 1000), rel=1e-14)
    assert _sphere_spacing(10_000, 4) == pytest.approx((2 * math.pi**2 / 10_000) ** (1 / 3), rel=1e-14)
    assert _sphere_spacing(100, 2) == pytest.approx(2 * math.pi / 100, rel=1e-14)
    assert _sphere_spacing(10, 2) == 0.5


def test_worst_direction_record():
    w = WorstDirection(np.array([0.6, 0.8]), -0.25, 1.0, 1.5, 2.0, 40, -0.2, 12)
    out = w.to_dict()
    assert out == {"direction": [0.6, 0.8], "margin": -0.25, "a_disturbance": 1.0, "a_maneuver": 1.5, "a_required": 2.5,
                   "a_attainable": 2.0, "n_evaluations": 40, "start_margin": -0.2, "n_starts": 12, "tied_directions": []}
    twin = WorstDirection(np.array([0.6, 0.8]), -0.25, 1.0, 1.5, 2.0, 40, -0.2, 12, np.array([[0.6, -0.8]]))
    assert twin.to_dict(channels=("n_z", "p_dot"))["tied_directions"] == [{"n_z": 0.6, "p_dot": -0.8}]
    assert w.to_dict(channels=("n_z", "p_dot"))["direction"] == {"n_z": 0.6, "p_dot": 0.8}
    with pytest.raises(ShapeError) as info:
        w.to_dict(channels=("n_z",))
    assert_message(info, "channels", "1 names", "2")
    lost = WorstDirection(np.array([1.0, 0.0]), -math.inf, math.inf, 1.0, 0.0, 1, -math.inf, 1)
    assert lost.to_dict()["margin"] is None and lost.to_dict()["a_disturbance"] is None


def test_worst_direction_input_errors():
    ams, hull, w, scales = small_case(3, 90)
    with pytest.raises(InputError, match="hull must be an alloc.geometry.hull.PointHull; got ndarray"):
        worst_margin_direction(ams, np.eye(3), w, scales)
    with pytest.raises(ShapeError, match=r"hull lives in R\^2; expected R\^3"):
        worst_margin_direction(ams, PointHull(random_cloud(2, 5, 1), np.zeros(2)), w, scales)
    with pytest.raises(InputError, match=r"scales\[0\] is -1.0"):
        worst_margin_direction(ams, hull, w, [-1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="n_start must be a positive integer; got 0"):
        worst_margin_direction(ams, hull, w, scales, n_start=0)
    with pytest.raises(ShapeError, match=r"start_directions must have shape \(n, 3\)"):
        worst_margin_direction(ams, hull, w, scales, start_directions=np.ones((2, 2)))
    with pytest.raises(ShapeError, match="channels has 2 names; expected 3"):
        worst_margin_direction(ams, hull, w, scales, n_start=50).to_dict(channels=("a", "b"))


# ---------------------------------------------------------------------------- the reference vehicle
def test_evtol8_worst_direction_beats_200k_uniform_directions(evtol8):
    r, limits, scales = evtol8
    hull = r.disturbance.hull
    wd = worst_margin_direction(r.ams, hull, limits, scales, start_directions=r.directions)
    assert wd.margin < 0
    plain = uniform_directions(200_000, 4, seed=123)
    scaled = uniform_directions(200_000, 4, seed=124) * scales
    for d in (plain, scaled):
        assert wd.margin <= margin_parts(r.ams, hull, limits, d)[0].min()
    res = exact_containment(r.ams, r.disturbance.points, limits)
    along = float(margin_parts(r.ams, hull, limits, res.disturbance_binding.point)[0][0])
    assert 1 - 1 / res.required_scale <= wd.margin <= along
    out = json.loads(json.dumps(wd.to_dict(channels=r.channels), allow_nan=False))
    assert set(out["direction"]) == set(r.channels)
    assert out["a_required"] == pytest.approx(wd.a_disturbance + wd.a_maneuver, rel=1e-15)


def test_evtol8_worst_direction_does_not_depend_on_the_start_grid(evtol8):
    r, limits, scales = evtol8
    hull = r.disturbance.hull
    found = [
        worst_margin_direction(r.ams, hull, limits, scales, n_start=n, seed=seed).margin
        for seed, n in ((0, 20_000), (0, 40_000), (1, 20_000), (2, 20_000), (22, 20_000), (0, 5_000))
    ]
    assert max(found) - min(found) <= 1e-6, found
    # every one reaches the worst direction through a disturbance point (a hull vertex: seed 22 stalls on
    # an edge next to one before the snap), found here by brute force over all 9,899 point directions
    pts = r.disturbance.points[1:]
    through_points = float(margin_parts(r.ams, hull, limits, pts)[0].min())
    assert_allclose(found, through_points, rtol=0, atol=1e-9)
