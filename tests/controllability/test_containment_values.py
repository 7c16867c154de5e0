"""Support functions, containment scales, margin statistics and their JSON records, by value.

Small sets whose answers can be written down: the cube |x_i| <= 1 (B = I),
points at known places, a maneuver box of known half-widths.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet
from alloc.controllability.containment import (
    WorstDirection,
    containment_scale,
    exact_containment,
    support_of_box,
    support_of_points,
)
from alloc.controllability.margins import MarginStats, margin_stats_per_row, margins
from alloc.errors import InputError, ShapeError

CUBE = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))


# ------------------------------------------------------------------ support functions
def test_support_of_points_takes_the_first_maximum_in_any_block_size():
    """Normals ±e_x, e_y; points (2, 0, 0) (first, the +x maximum), (-1, 3, 0), (2, 0, 0) again: h = (2, 1, 3),
    arg-max (0, 1, 1) whether the points are scored together or one at a time."""
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    p = np.array([[2.0, 0.0, 0.0], [-1.0, 3.0, 0.0], [2.0, 0.0, 0.0]])
    for chunk in (65_536, 3, 1):
        h, arg = support_of_points(n, p, chunk_elements=chunk)
        assert np.array_equal(h, [2.0, 1.0, 3.0]) and np.array_equal(arg, [0, 1, 1]), chunk


def test_support_of_points_names_its_arguments():
    with pytest.raises(ShapeError, match=r"^normals "):
        support_of_points(np.ones(3), np.ones((2, 3)))
    with pytest.raises(ShapeError, match=r"^points must have shape \(n, 3\)"):
        support_of_points(np.eye(3), np.ones((2, 2)))


def test_support_of_a_box_with_a_zero_half_width():
    """|x| <= 0, |y| <= 2: h along (1, -1) is 2 with the corner (0, -2); a zero half-width is allowed, a negative
    one is not."""
    h, corner = support_of_box(np.array([[1.0, -1.0]]), [0.0, 2.0])
    assert h[0] == 2.0 and np.array_equal(corner[0], [0.0, -2.0])
    with pytest.raises(InputError, match=r"^half_widths must be non-negative; half_widths\[1\] is -1.0"):
        support_of_box(np.array([[1.0, -1.0]]), [0.0, -1.0])


# -------------------------------------------------------------------- containment scale
def test_containment_scale_with_more_facets_than_dimensions():
    """Four facets in the plane (f = 4, k = 2): s = min b/h over h > 0 = min(2/1, 3/0.5) = 2 at facet 0."""
    n = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    s, j = containment_scale(n, [2.0, 3.0, 1.0, 1.0], [1.0, 0.5, 0.0, -1.0])
    assert s == 2.0 and j == 0
    with pytest.raises(ShapeError, match=r"^offsets "):
        containment_scale(n, [2.0, 3.0], [1.0, 0.5, 0.0, -1.0])
    with pytest.raises(ShapeError, match=r"^support "):
        containment_scale(n, [2.0, 3.0, 1.0, 1.0], [1.0, 0.5])
    for bad in (-1.0, math.inf, math.nan):
        with pytest.raises(InputError, match=r"^support_tol must be a finite number >= 0; got"):
            containment_scale(n, [2.0, 3.0, 1.0, 1.0], [1.0, 0.5, 0.0, -1.0], support_tol=bad)


# ---------------------------------------------------------------------- JSON records
def test_containment_records_hold_every_value():
    """Points (0.5, 0, 0) and (0, 0.25, 0) in the cube with the box |x_i| <= 0.1: the disturbance scale is
    1/0.5 = 2 (facet +x, point 0); the required one 1/(0.5 + 0.1) = 5/3 (facet +x, corner (0.1, ±0.1, ±0.1))."""
    res = exact_containment(CUBE, [[0.5, 0.0, 0.0], [0.0, 0.25, 0.0]], [0.1, 0.1, 0.1])
    assert res.disturbance_scale == 2.0 and res.required_scale == pytest.approx(1 / 0.6, rel=1e-15)
    out = res.to_dict()
    assert set(out) == {"controllable", "disturbance_scale", "required_scale", "disturbance_binding", "required_binding",
                        "n_points", "disturbance_points_outside", "outside_indices", "worst_point_index",
                        "worst_point_violation", "worst_point_scale", "tol", "ams_size"}
    assert out["controllable"] is True and out["disturbance_scale"] == 2.0 and out["required_scale"] == res.required_scale
    assert out["disturbance_binding"] == res.disturbance_binding.to_dict()
    assert out["required_binding"] == res.required_binding.to_dict()
    assert out["n_points"] == 2 and out["disturbance_points_outside"] == 0 and out["outside_indices"] == []
    assert out["worst_point_index"] == 0 and out["worst_point_violation"] == -0.5 and out["worst_point_scale"] == 2.0
    assert out["tol"] == 1e-12 and out["ams_size"] == 3.0
    b = res.required_binding.to_dict()
    assert b["scale"] == res.required_scale and b["facet"] == res.required_binding.facet
    assert b["normal"] == [1.0, 0.0, 0.0] and b["offset"] == 1.0 and b["point_index"] == 0 and b["point"] == [0.5, 0.0, 0.0]
    assert b["maneuver_corner"][0] == 0.1 and b["support_disturbance"] == 0.5
    assert b["support_maneuver"] == pytest.approx(0.1) and b["support"] == pytest.approx(0.6)
    d = res.disturbance_binding.to_dict()
    assert d["maneuver_corner"] is None and d["support_maneuver"] == 0.0 and d["support"] == 0.5


def test_a_point_set_at_the_origin_has_no_disturbance_binding_in_the_record():
    res = exact_containment(CUBE, [[0.0, 0.0, 0.0]], [0.5, 0.5, 0.5])
    out = res.to_dict()
    assert out["disturbance_scale"] is None and out["disturbance_binding"] is None
    assert out["required_scale"] == 2.0 and out["required_binding"]["support_maneuver"] == 0.5


def test_worst_direction_record():
    w = WorstDirection(np.array([0.6, 0.8]), -0.25, 1.0, 1.5, 2.0, 40, -0.2, 12)
    out = w.to_dict()
    assert out == {"direction": [0.6, 0.8], "margin": -0.25, "a_disturbance": 1.0, "a_maneuver": 1.5, "a_required": 2.5,
                   "a_attainable": 2.0, "n_evaluations": 40, "start_margin": -0.2, "n_starts": 12, "tied_directions": []}
    twin = WorstDirection(np.array([0.6, 0.8]), -0.25, 1.0, 1.5, 2.0, 40, -0.2, 12, np.array([[0.6, -0.8]]))
    assert twin.to_dict(channels=("n_z", "p_dot"))["tied_directions"] == [{"n_z": 0.6, "p_dot": -0.8}]
    assert w.to_dict(channels=("n_z", "p_dot"))["direction"] == {"n_z": 0.6, "p_dot": 0.8}
    with pytest.raises(ShapeError, match=r"^channels has 1 names; expected 2"):
        w.to_dict(channels=("n_z",))
    lost = WorstDirection(np.array([1.0, 0.0]), -math.inf, math.inf, 1.0, 0.0, 1, -math.inf, 1)
    assert lost.to_dict()["margin"] is None and lost.to_dict()["a_disturbance"] is None


# ------------------------------------------------------------------------ margins
def test_margin_equation_32_and_its_statistics():
    """m = (a_AMS - a_RMS)/a_AMS; nothing attainable but something required is -inf, nothing either way 0
    (quietly: the 1/0 and 0/0 on the way raise no warning)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = margins(np.array([2.0, 1.0, 0.0, 0.0]), np.array([1.0, 1.5, 1.0, 0.0]))
    assert np.array_equal(m, [0.5, -0.5, -np.inf, 0.0])
    stats = MarginStats.of(np.array([0.5, -0.5, 0.25, 0.0]))
    assert (stats.n_directions, stats.mean_margin, stats.min_margin, stats.failure_percent, stats.grid_controllable) == (
        4, 0.0625, -0.5, 25.0, False)
    lost = MarginStats.of(None)
    assert lost.n_directions == 0 and math.isnan(lost.mean_margin) and math.isnan(lost.min_margin)
    assert lost.failure_percent == 100.0 and lost.grid_controllable is False
    assert MarginStats.of(None, 7).n_directions == 7
    rows = margin_stats_per_row(np.array([[0.5, -0.5], [0.25, 0.75]]))
    assert_allclose(rows["mean_margin"], [0.0, 0.5]) and np.array_equal(rows["controllable"], [0.0, 1.0])
    assert np.array_equal(rows["failure_percent"], [50.0, 0.0]) and np.array_equal(rows["min_margin"], [-0.5, 0.25])


# ------------------------------------------------------- exact containment from a boundary origin
def test_points_seen_from_an_origin_on_a_facet():
    """The cube seen from (1, 0, 0), on its +x facet (offset 0).  Point (0.5, 0, 0) leaves through that facet:
    own scale 0.  (0, 0.5, 0) runs along it and reaches y = 1 at scale 2; (-0.5, 0, 0) reaches x = -1 at 4; the
    origin itself has scale inf.  No warning is raised on the way (1/0 is masked)."""
    import warnings

    ams = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3), origin=[1.0, 0.0, 0.0])
    pts = [[0.0, 0.5, 0.0], [-0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = exact_containment(ams, pts, [0.1, 0.1, 0.1], tol=0.0)
    assert np.array_equal(res.point_scales, [2.0, 4.0, np.inf, 0.0])
    assert res.disturbance_scale == 0.0 and res.disturbance_binding.point_index == 3
    assert res.outside_indices.tolist() == [3] and res.worst_point_index == 3
    assert res.worst_point_violation == pytest.approx(0.5) and res.tol == 0.0
    only_inside = exact_containment(ams, pts[:3], [0.1, 0.1, 0.1])
    assert np.array_equal(only_inside.point_scales, [2.0, 4.0, np.inf])


def test_ties_between_points_in_different_blocks_keep_the_first():
    """Two copies of (0.5, 0, 0) scored one per block (6 facets, 6-element blocks): the binding point is index 0."""
    res = exact_containment(CUBE, [[0.5, 0.0, 0.0], [0.5, 0.0, 0.0]], [0.1, 0.1, 0.1], chunk_elements=6)
    assert res.disturbance_binding.point_index == 0 and res.required_binding.point_index == 0


def test_a_negative_offset_names_the_worst_facet():
    from alloc.errors import OriginOutsideError

    n = np.eye(3)
    with pytest.raises(OriginOutsideError, match=(
            r"^offsets\[2\] is -2 < 0: the reference point lies outside that facet; expected offsets >= 0 "
            r"\(reference point inside the set or on its boundary\)$")):
        containment_scale(n, [1.0, -0.5, -2.0], [1.0, 1.0, 1.0])


def test_grid_verdict_counts_a_zero_margin_as_met():
    stats = MarginStats.of(np.array([0.0, 0.5]))
    assert stats.grid_controllable is True and stats.failure_percent == 0.0 and stats.min_margin == 0.0


def test_outside_tolerance_is_relative_to_the_set_size():
    """The cube has size 3: a point 1e-12 beyond a facet is inside with the default tol (1e-12 x 3), 1e-11 is not."""
    res = exact_containment(CUBE, [[1 + 1e-12, 0.0, 0.0], [1 + 1e-11, 0.0, 0.0]], [0.1, 0.1, 0.1])
    assert res.outside_indices.tolist() == [1]


def test_block_size_must_be_a_positive_integer():
    for bad in (True, 2.5, 0):
        with pytest.raises(InputError, match=r"^chunk_elements must be a positive integer; got"):
            support_of_points(np.eye(3), np.ones((2, 3)), chunk_elements=bad)


def test_start_spacing_is_the_typical_angle_between_uniform_points():
    """(area of the unit sphere of R^k / n)^(1/(k-1)), capped at 0.5 rad: 4π/1000 → 0.1121 on S², 2π²/10⁴ → 0.1250
    on S³; on the circle 2π/100 = 0.0628 and 2π/10 capped to 0.5."""
    from alloc.controllability.containment import _sphere_spacing

    assert _sphere_spacing(1000, 3) == pytest.approx(math.sqrt(4 * math.pi / 1000), rel=1e-14)
    assert _sphere_spacing(10_000, 4) == pytest.approx((2 * math.pi**2 / 10_000) ** (1 / 3), rel=1e-14)
    assert _sphere_spacing(100, 2) == pytest.approx(2 * math.pi / 100, rel=1e-14)
    assert _sphere_spacing(10, 2) == 0.5


def test_box_and_scale_checks_name_the_normals():
    with pytest.raises(ShapeError, match=r"^normals "):
        support_of_box(np.ones(3), [1.0, 1.0, 1.0])
    with pytest.raises(ShapeError, match=r"^normals "):
        containment_scale(np.ones(3), [1.0], [1.0])
