"""Exact containment (:mod:`alloc.controllability.containment`): support functions, containment scales,
their certificates and records, and the exact verdict where a direction grid says otherwise.

Known answers come from small sets whose values can be written down: the cube |x_i| <= 1 (B = I), boxes,
points at known places, a maneuver box of known half-widths; random cases are checked against brute force
and LPs.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import assert_message, box_ams, box_corners, random_ams, random_cloud
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet, boundary_scale
from alloc.aircraft import load_plant
from alloc.controllability.containment import (
    OUTSIDE_TOL,
    containment_scale,
    exact_containment,
    support_of_box,
    support_of_points,
)
from alloc.controllability.requirements import Requirements
from alloc.controllability.worst_direction import margin_parts, worst_margin_direction
from alloc.errors import InputError, NonFiniteError, OriginOutsideError, ShapeError
from alloc.geometry.hull import PointHull

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
CUBE = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
EVTOL = load_plant("evtol8")
FAST = Requirements(n_phi=3, n_theta=3, n_beta=(6, 6, 12))


# -------------------------------------------------------------------------------- support functions
def test_support_of_points_against_brute_force_with_many_chunks():
    rng = np.random.default_rng(1)
    normals = rng.standard_normal((37, 4))
    points = rng.standard_normal((5003, 4)) * [1.0, 10.0, 0.1, 3.0]
    brute = points @ normals.T
    for chunk in (1, 97, 4096, 10**9):
        h, arg = support_of_points(normals, points, chunk_elements=chunk)
        assert_allclose(h, brute.max(axis=0), rtol=1e-14, atol=0, err_msg=f"chunk {chunk}")
        assert_allclose(np.einsum("fk,fk->f", normals, points[arg]), h, rtol=1e-14, atol=0)
        np.testing.assert_array_equal(arg, brute.argmax(axis=0))


def test_support_of_points_takes_the_first_maximum_in_any_block_size():
    """Normals ±e_x, e_y; points (2, 0, 0) (first, the +x maximum), (-1, 3, 0), (2, 0, 0) again: h = (2, 1, 3),
    arg-max (0, 1, 1) whether the points are scored together or one at a time."""
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    p = np.array([[2.0, 0.0, 0.0], [-1.0, 3.0, 0.0], [2.0, 0.0, 0.0]])
    for chunk in (65_536, 3, 1):
        h, arg = support_of_points(n, p, chunk_elements=chunk)
        assert np.array_equal(h, [2.0, 1.0, 3.0]) and np.array_equal(arg, [0, 1, 1]), chunk


def test_ties_between_points_in_different_blocks_keep_the_first():
    """Two copies of (0.5, 0, 0) scored one per block (6 facets, 6-element blocks): the binding point is index 0."""
    res = exact_containment(CUBE, [[0.5, 0.0, 0.0], [0.5, 0.0, 0.0]], [0.1, 0.1, 0.1], chunk_elements=6)
    assert res.disturbance_binding.point_index == 0 and res.required_binding.point_index == 0


def test_support_of_box_against_all_corners_and_sign_zero_is_plus():
    rng = np.random.default_rng(2)
    half = np.array([0.3, 1.5, 0.7, 2.0])
    normals = rng.standard_normal((50, 4))
    normals[0] = [0.0, 1.0, 0.0, -1.0]
    h, corner = support_of_box(normals, half)
    corners = box_corners(half)
    assert_allclose(h, (normals @ corners.T).max(axis=1), rtol=1e-15)
    assert_allclose(np.einsum("fk,fk->f", normals, corner), h, rtol=1e-15)
    assert_allclose(np.abs(corner), np.broadcast_to(half, corner.shape), rtol=0, atol=0)
    np.testing.assert_array_equal(corner[0], [0.3, 1.5, 0.7, -2.0])


def test_support_of_a_box_with_a_zero_half_width():
    """|x| <= 0, |y| <= 2: h along (1, -1) is 2 with the corner (0, -2); a zero half-width is allowed, a negative
    one is not."""
    h, corner = support_of_box(np.array([[1.0, -1.0]]), [0.0, 2.0])
    assert h[0] == 2.0 and np.array_equal(corner[0], [0.0, -2.0])
    with pytest.raises(InputError) as info:
        support_of_box(np.array([[1.0, -1.0]]), [0.0, -1.0])
    assert_message(info, "half_widths", "non-negative", "half_widths[1]", "-1.0")


def test_support_input_errors_name_the_argument():
    with pytest.raises(ShapeError, match=r"points must have shape \(n, 3\)"):
        support_of_points(np.ones((2, 3)), np.ones((4, 2)))
    with pytest.raises(NonFiniteError, match="points must be finite"):
        support_of_points(np.ones((2, 2)), [[0.0, np.nan]])
    with pytest.raises(ShapeError, match="half_widths has length 2; expected 3"):
        support_of_box(np.ones((2, 3)), [1.0, 1.0])
    with pytest.raises(InputError, match=r"half_widths\[1\] is -0.5"):
        support_of_box(np.ones((2, 2)), [1.0, -0.5])
    with pytest.raises(InputError, match="chunk_elements must be a positive integer"):
        support_of_points(np.ones((2, 2)), np.ones((3, 2)), chunk_elements=0)


def test_support_of_points_names_its_arguments():
    with pytest.raises(ShapeError) as info:
        support_of_points(np.ones(3), np.ones((2, 3)))
    assert_message(info, "normals", "2-D", "(3,)")
    with pytest.raises(ShapeError) as info:
        support_of_points(np.eye(3), np.ones((2, 2)))
    assert_message(info, "points", "(n, 3)", "(2, 2)")


def test_block_size_must_be_a_positive_integer():
    for bad in (True, 2.5, 0):
        with pytest.raises(InputError) as info:
            support_of_points(np.eye(3), np.ones((2, 3)), chunk_elements=bad)
        assert_message(info, "chunk_elements", "positive integer", str(bad))


def test_box_and_scale_checks_name_the_normals():
    with pytest.raises(ShapeError) as info:
        support_of_box(np.ones(3), [1.0, 1.0, 1.0])
    assert_message(info, "normals", "2-D", "(3,)")
    with pytest.raises(ShapeError) as info:
        containment_scale(np.ones(3), [1.0], [1.0])
    assert_message(info, "normals", "2-D", "(3,)")


# -------------------------------------------------------------------------------- containment scale
def test_containment_scale_known_values():
    n = np.eye(2)
    assert containment_scale(n, [1.0, 2.0], [0.5, 4.0]) == (0.5, 1)
    assert containment_scale(n, [1.0, 2.0], [0.0, -1.0]) == (math.inf, -1)  # nothing reaches out
    assert containment_scale(n, [0.0, 2.0], [1e-3, 4.0]) == (0.0, 0)  # zero offset, facing: exactly 0
    assert containment_scale(n, [0.0, 2.0], [0.0, 4.0]) == (0.5, 1)  # zero offset, not facing: ignored
    assert containment_scale(n, [0.0, 2.0], [1e-15, 4.0], support_tol=1e-13) == (0.5, 1)


def test_containment_scale_with_more_facets_than_dimensions():
    """Four facets in the plane (f = 4, k = 2): s = min b/h over h > 0 = min(2/1, 3/0.5) = 2 at facet 0."""
    n = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    s, j = containment_scale(n, [2.0, 3.0, 1.0, 1.0], [1.0, 0.5, 0.0, -1.0])
    assert s == 2.0 and j == 0
    with pytest.raises(ShapeError) as info:
        containment_scale(n, [2.0, 3.0], [1.0, 0.5, 0.0, -1.0])
    assert_message(info, "offsets", "length 2", "4")
    with pytest.raises(ShapeError) as info:
        containment_scale(n, [2.0, 3.0, 1.0, 1.0], [1.0, 0.5])
    assert_message(info, "support", "length 2", "4")
    for bad in (-1.0, math.inf, math.nan):
        with pytest.raises(InputError) as info:
            containment_scale(n, [2.0, 3.0, 1.0, 1.0], [1.0, 0.5, 0.0, -1.0], support_tol=bad)
        assert_message(info, "support_tol", "finite number >= 0", str(bad))


def test_containment_scale_negative_offset_is_origin_outside():
    with pytest.raises(OriginOutsideError, match=r"offsets\[1\] is -0.25 < 0"):
        containment_scale(np.eye(2), [1.0, -0.25], [1.0, 1.0])
    with pytest.raises(ShapeError, match="support has length 3; expected 2"):
        containment_scale(np.eye(2), [1.0, 1.0], [1.0, 1.0, 1.0])


def test_a_negative_offset_names_the_worst_facet():
    n = np.eye(3)
    with pytest.raises(OriginOutsideError) as info:
        containment_scale(n, [1.0, -0.5, -2.0], [1.0, 1.0, 1.0])
    assert_message(info, "offsets[2] is -2 < 0", "outside that facet", "offsets >= 0", "inside the set or on its boundary")


# -------------------------------------------------------------------------------- exact containment
def test_box_inside_box_scale_is_the_ratio_of_half_widths():
    a = np.array([2.0, 3.0, 5.0])
    c = np.array([1.0, 2.5, 1.0])
    w = np.array([0.5, 0.25, 1.5])
    res = exact_containment(box_ams(a), np.vstack([np.zeros(3), box_corners(c)]), w)
    assert res.disturbance_scale == pytest.approx(min(a / c), rel=1e-15)  # 3 / 2.5
    assert res.required_scale == pytest.approx(min(a / (c + w)), rel=1e-15)  # 3 / 2.75
    assert_allclose(np.abs(res.disturbance_binding.normal), [0.0, 1.0, 0.0], atol=1e-15)
    assert res.disturbance_points_outside == 0 and res.controllable
    # the hull pokes out when c_1 > a_1: all 8 corners are outside
    res = exact_containment(box_ams(a), np.vstack([np.zeros(3), box_corners([2.5, 1.0, 1.0])]), w)
    assert res.disturbance_scale == pytest.approx(0.8, rel=1e-15)
    assert res.disturbance_points_outside == 8 and not res.controllable
    assert_allclose(res.worst_point_violation, 0.5, rtol=1e-14)
    np.testing.assert_array_equal(res.outside_indices, np.arange(1, 9))


def test_set_touching_the_boundary_has_scale_exactly_one():
    cube = box_ams(np.ones(3))
    res = exact_containment(cube, box_corners(np.ones(3)), [0.1, 0.1, 0.1])
    assert res.disturbance_scale == 1.0
    assert res.disturbance_points_outside == 0
    assert res.required_scale == pytest.approx(1.0 / 1.1, rel=1e-15)
    ams = random_ams(4, 7, 3)
    res = exact_containment(ams, ams.vertices - ams.origin, np.full(4, 0.1))
    assert res.disturbance_scale == pytest.approx(1.0, rel=1e-12)
    assert res.disturbance_points_outside == 0


@pytest.mark.parametrize(("k", "m", "seed"), [(3, 6, 10), (3, 9, 11), (4, 8, 12), (4, 11, 13)])
def test_scales_against_lp_rays(k, m, seed):
    """s p* inside and (s + 1e-9) p* outside, by the LP ray scale of lp:highs; the min over all points is s too."""
    ams = random_ams(k, m, seed)
    pts = random_cloud(k, 25, seed + 100, spread=2.0)
    w = np.random.default_rng(seed).uniform(0.05, 0.4, k)
    res = exact_containment(ams, pts, w)
    for scale, bind, target in (
        (res.disturbance_scale, res.disturbance_binding, res.disturbance_binding.point),
        (res.required_scale, res.required_binding, res.required_binding.point + res.required_binding.maneuver_corner),
    ):
        lam = float(boundary_scale(ams, target, method="lp:highs")[0])
        assert scale * (1 - 1e-10) <= lam < scale + 1e-9, f"scale {scale!r}, LP ray scale {lam!r}"
        # the certificate: scale * target lies on the binding facet
        assert_allclose(bind.normal @ (scale * target), bind.offset, rtol=1e-12)
        assert_allclose(bind.support, bind.normal @ target, rtol=1e-13)
    lam_all = boundary_scale(ams, pts[1:], method="lp:highs")
    assert_allclose(lam_all.min(), res.disturbance_scale, rtol=1e-9)
    assert_allclose(res.point_scales[1:], lam_all, rtol=1e-9)


@pytest.mark.parametrize("seed", [20, 21, 22])
def test_minkowski_sum_scale_equals_brute_force_on_the_explicit_sum(seed):
    k = 4
    ams = random_ams(k, 9, seed)
    pts = random_cloud(k, 40, seed, spread=1.5)
    w = np.random.default_rng(seed).uniform(0.05, 0.5, k)
    res = exact_containment(ams, pts, w)
    cloud = (pts[:, None, :] + box_corners(w)[None, :, :]).reshape(-1, k)
    h = (cloud @ ams.normals.T).max(axis=0)
    facing = h > 0
    brute = float(np.min(ams.offsets[facing] / h[facing]))
    assert_allclose(res.required_scale, brute, rtol=1e-13)
    h_d = (pts @ ams.normals.T).max(axis=0)
    assert_allclose(res.disturbance_scale, float(np.min(ams.offsets[h_d > 0] / h_d[h_d > 0])), rtol=1e-13)


def test_point_scales_worst_point_and_outside_mask_against_brute_force():
    ams = random_ams(4, 8, 30)
    pts = random_cloud(4, 300, 31, spread=3.0)
    res = exact_containment(ams, pts, np.full(4, 0.1))
    viol = (pts @ ams.normals.T - ams.offsets).max(axis=1)
    np.testing.assert_array_equal(res.outside_mask, viol > OUTSIDE_TOL * ams.size)
    assert res.disturbance_points_outside == int(np.sum(viol > OUTSIDE_TOL * ams.size)) > 0
    assert res.worst_point_index == int(np.argmax(viol))
    assert_allclose(res.worst_point_violation, viol.max(), rtol=1e-14)
    own = 1.0 / (pts[1:] @ (ams.normals / ams.offsets[:, None]).T).max(axis=1)
    assert_allclose(res.point_scales[1:], own, rtol=1e-13)
    assert res.point_scales[0] == math.inf  # the origin
    assert_allclose(res.point_scales.min(), res.disturbance_scale, rtol=1e-15)  # b/h vs 1/(h/b): an ulp
    assert res.worst_point_scale == res.point_scales[res.worst_point_index]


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


def test_outside_tolerance_is_relative_to_the_set_size():
    """The cube has size 3: a point 1e-12 beyond a facet is inside with the default tol (1e-12 x 3), 1e-11 is not."""
    res = exact_containment(CUBE, [[1 + 1e-12, 0.0, 0.0], [1 + 1e-11, 0.0, 0.0]], [0.1, 0.1, 0.1])
    assert res.outside_indices.tolist() == [1]


def test_flat_ams_gives_exact_zero():
    rng = np.random.default_rng(40)
    B = rng.standard_normal((3, 5))
    B[2] = 0.4 * B[0] - 1.3 * B[1]  # rank 2 in R^3
    ams = AttainableMomentSet(B, -np.ones(5), np.ones(5))
    assert ams.is_flat
    res = exact_containment(ams, random_cloud(3, 20, 41), [0.1, 0.1, 0.1])
    assert res.disturbance_scale == 0.0 and res.required_scale == 0.0
    assert res.disturbance_binding.facet >= ams.n_facets  # one of the ±w equality rows
    assert res.disturbance_binding.offset == 0.0
    # points inside the flat set: the hull fits (scale 2: the set's vertices halved), the box never does
    inside = 0.5 * (ams.vertices - ams.origin)
    res = exact_containment(ams, inside, [0.1, 0.1, 0.1])
    assert res.disturbance_scale == pytest.approx(2.0, rel=1e-12)
    assert res.disturbance_points_outside == 0
    assert res.required_scale == 0.0 and res.required_binding.facet >= ams.n_facets


def test_hover_on_the_boundary_gives_exact_zero():
    # B = I, u_1 in [0, 1], u_2 in [-1, 1], origin (0, 0): the facet x_1 >= 0 passes through the origin.
    ams = AttainableMomentSet(np.eye(2), [0.0, -1.0], [1.0, 1.0])
    assert np.any(ams.offsets == 0.0)
    res = exact_containment(ams, [[0.0, 0.0], [0.5, 0.5], [-1e-3, 0.2]], [0.1, 0.1])
    assert res.disturbance_scale == 0.0 and res.required_scale == 0.0
    assert_allclose(res.disturbance_binding.normal, [-1.0, 0.0], atol=1e-15)
    res = exact_containment(ams, [[0.0, 0.0], [0.5, 0.5], [0.25, -0.8]], [0.1, 0.1])
    assert res.disturbance_scale == pytest.approx(1.25, rel=1e-15)  # 1 / 0.8 on x_2 >= -1
    assert res.required_scale == 0.0  # the maneuver box leaves through x_1 >= 0


def test_origin_only_gives_inf_and_json_null():
    res = exact_containment(box_ams(np.ones(2)), np.zeros((3, 2)), [0.5, 0.25])
    assert res.disturbance_scale == math.inf and res.disturbance_binding is None
    assert res.required_scale == pytest.approx(2.0, rel=1e-15)
    out = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert out["disturbance_scale"] is None and out["disturbance_binding"] is None
    assert out["required_binding"]["maneuver_corner"] == [0.5, 0.25]


def test_a_point_set_at_the_origin_has_no_disturbance_binding_in_the_record():
    res = exact_containment(CUBE, [[0.0, 0.0, 0.0]], [0.5, 0.5, 0.5])
    out = res.to_dict()
    assert out["disturbance_scale"] is None and out["disturbance_binding"] is None
    assert out["required_scale"] == 2.0 and out["required_binding"]["support_maneuver"] == 0.5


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


def test_result_is_frozen_and_read_only_and_serialises():
    res = exact_containment(box_ams(np.array([1.0, 2.0])), [[0.0, 0.0], [1.5, 0.5]], [0.1, 0.1])
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.required_scale = 2.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        res.outside_mask[0] = True
    out = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert out["disturbance_points_outside"] == 1 and out["outside_indices"] == [1]
    assert out["controllable"] is False
    assert out["disturbance_scale"] == pytest.approx(1 / 1.5, rel=1e-15)
    assert out["required_binding"]["support"] == pytest.approx(1.6, rel=1e-15)


def test_exact_containment_input_errors():
    ams = box_ams(np.ones(3))
    with pytest.raises(InputError, match="ams must be an AttainableMomentSet; got ndarray"):
        exact_containment(np.eye(3), np.zeros((1, 3)), np.ones(3))
    with pytest.raises(ShapeError, match=r"points must have shape \(n, 3\) for a set in R\^3; got shape \(2, 2\)"):
        exact_containment(ams, np.zeros((2, 2)), np.ones(3))
    with pytest.raises(NonFiniteError, match="points must be finite"):
        exact_containment(ams, [[0.0, np.inf, 0.0]], np.ones(3))
    with pytest.raises(ShapeError, match="maneuver_half_widths has length 2; expected 3"):
        exact_containment(ams, np.zeros((1, 3)), np.ones(2))
    with pytest.raises(InputError, match=r"maneuver_half_widths\[2\] is 0.0; expected every entry > 0"):
        exact_containment(ams, np.zeros((1, 3)), [1.0, 1.0, 0.0])
    with pytest.raises(InputError, match="tol must be a finite number >= 0"):
        exact_containment(ams, np.zeros((1, 3)), np.ones(3), tol=-1.0)


# --------------------------------------------------------------------------------------- properties
@st.composite
def clouds(draw):
    k = draw(st.sampled_from((2, 3, 4)))
    seed = draw(st.integers(0, 2**32 - 1))
    p = draw(st.integers(2, 30))
    return random_ams(k, k + 3, seed % 1000), random_cloud(k, p, seed, spread=draw(st.floats(0.1, 3.0)))


@SETTINGS
@given(clouds(), st.floats(1e-3, 1e3))
def test_property_homogeneity(case, c):
    """Scaling the points by c scales the disturbance scale by 1/c."""
    ams, pts = case
    w = np.full(ams.k, 0.1)
    s1 = exact_containment(ams, pts, w).disturbance_scale
    s2 = exact_containment(ams, c * pts, w).disturbance_scale
    assert_allclose(s2, s1 / c, rtol=1e-12)


@SETTINGS
@given(clouds(), st.integers(0, 2**32 - 1))
def test_property_adding_an_inner_point_changes_nothing(case, seed):
    """A convex combination of the points is inside their hull: both scales stay the same."""
    ams, pts = case
    w = np.full(ams.k, 0.2)
    base = exact_containment(ams, pts, w)
    weights = np.random.default_rng(seed).dirichlet(np.ones(pts.shape[0]))
    more = exact_containment(ams, np.vstack([pts, weights @ pts]), w)
    assert_allclose(more.disturbance_scale, base.disturbance_scale, rtol=1e-13)
    assert_allclose(more.required_scale, base.required_scale, rtol=1e-13)


@SETTINGS
@given(clouds(), st.floats(0.01, 1.0), st.floats(1.0, 5.0))
def test_property_required_below_disturbance_and_monotone_in_the_box(case, width, grow):
    """required <= disturbance; a larger maneuver box never raises the required scale; order of points is irrelevant."""
    ams, pts = case
    w = np.full(ams.k, width)
    a = exact_containment(ams, pts, w)
    b = exact_containment(ams, pts, grow * w)
    c = exact_containment(ams, pts[::-1], w)
    assert a.required_scale <= a.disturbance_scale
    assert b.required_scale <= a.required_scale * (1 + 1e-15)
    # the same value up to the rounding of each support value n . p (k products and sums: a few ulp; the BLAS may
    # round a point's product by its column position, so reversing the points can change the last bit)
    rtol = 4 * ams.k * np.finfo(float).eps
    assert_allclose(c.disturbance_scale, a.disturbance_scale, rtol=rtol)
    assert_allclose(c.required_scale, a.required_scale, rtol=rtol)


# ---------------------------------------------------- the exact verdict where a grid says otherwise
def test_coarse_grid_says_controllable_exact_check_says_not():
    """A thin needle of disturbances at 20 deg between the 45-deg grid directions pokes out of the unit square."""
    ams = box_ams(np.ones(2))
    tip = 1.3 * np.array([math.cos(math.radians(20)), math.sin(math.radians(20))])
    side = 0.01 * np.array([-math.sin(math.radians(20)), math.cos(math.radians(20))])
    pts = np.array([[0.0, 0.0], tip + side, tip - side])
    w = np.array([0.05, 0.05])
    hull = PointHull(pts, np.zeros(2))
    grid = np.array([[math.cos(a), math.sin(a)] for a in np.radians(np.arange(0, 360, 45))])
    m_grid, a_d, a_m, a_a = margin_parts(ams, hull, w, grid)
    assert np.min(a_a - (a_d + a_m)) >= 0 and m_grid.min() > 0.9  # eq. 31 on the grid: controllable
    res = exact_containment(ams, pts, w)
    assert not res.controllable and res.disturbance_points_outside == 2
    tip_x = float(np.max(pts[:, 0]))
    assert res.disturbance_scale == pytest.approx(1.0 / tip_x, rel=1e-15)
    wd = worst_margin_direction(ams, hull, w, [1.0, 1.0], start_directions=grid, n_start=500)
    assert wd.margin < 1 - tip_x < 0


def test_evtol8_exact_check_says_not_controllable_where_the_grid_says_controllable(evtol8):
    r, limits, _ = evtol8
    assert r.grid_controllable  # eq. 31 on the paper's 12 x 12 x 24 grid
    assert not r.controllable  # the exact verdict of the result itself
    pts = r.disturbance.points
    res = exact_containment(r.ams, pts, limits)
    brute = int(np.sum((pts @ r.ams.normals.T - r.ams.offsets).max(axis=1) > OUTSIDE_TOL * r.ams.size))
    assert res.disturbance_points_outside == brute == 440
    assert not res.controllable
    assert res.required_scale < res.disturbance_scale < 1.0
    assert_allclose(res.disturbance_scale, boundary_scale(r.ams, res.disturbance_binding.point, method="lp:highs")[0], rtol=1e-9)


# -------------------------------------------------------- the design's scales are exact containment
def test_design_scales_are_the_exact_containment_of_all_disturbance_points():
    """The design's scales (from the disturbance hull's vertices) equal exact containment of all 9,899 points."""
    from alloc.aircraft import hover_ams
    from alloc.controllability.containment import exact_containment
    from alloc.design.problem import DesignProblem

    problem = DesignProblem(EVTOL, FAST.with_(channels=("n_z", "p_dot", "r_dot"), n_beta=(12, 24)))
    for tilt_deg in (5.0, 14.8, 19.9):
        tilts = np.sign(EVTOL.tilts_rad) * np.radians(tilt_deg)
        ams = hover_ams(EVTOL, tilts, problem.channels)
        limits = [problem.requirements.maneuver[c] for c in problem.channels]
        full = exact_containment(ams, problem.rms.disturbance.points, limits)
        d_scale, r_scale = problem.scales(tilts)
        assert d_scale == pytest.approx(full.disturbance_scale, rel=1e-12)
        assert r_scale == pytest.approx(full.required_scale, rel=1e-12)
    by_scale = DesignProblem(EVTOL, problem.requirements, objective="required_scale")
    assert by_scale.objective_value(EVTOL.tilts_rad) == -by_scale.scales(EVTOL.tilts_rad)[1]
    with pytest.raises(InputError, match="objective must be one of cost, required_scale"):
        DesignProblem(EVTOL, problem.requirements, objective="volume")


# --------------------------------------------------------------------------- float range (no overflow to a yes)
def test_a_huge_maneuver_box_gives_its_tiny_scale_not_inf():
    """Cube |x_i| <= 1, point (0.5, 0, 0), box half-widths 1e300: s (D ⊕ M) fits exactly for s = 1 / 1e300.

    Every facet of the cube has h_D + h_M = 1e300 (+0.5 on the +x facet), so the exact required scale is
    1e-300 (to one ulp); before the scaled arithmetic the norm of the half-widths overflowed, every facet
    counted as not facing, and the scale was inf with ``controllable`` True.
    """
    cube = box_ams(np.ones(3))
    res = exact_containment(cube, [[0.5, 0.0, 0.0]], [1e300] * 3)
    assert math.isclose(res.required_scale, 1e-300, rel_tol=4e-16)
    assert res.controllable is False
    assert res.disturbance_scale == 2.0
    assert res.required_binding is not None and res.required_binding.support_maneuver == 1e300


@pytest.mark.parametrize("big", [1e300, 1e308, np.finfo(float).max])
def test_points_and_boxes_at_the_float_limit_keep_exact_scales(big):
    """A point at ``big`` on each axis: its own scale is 1/big (the cube's facets at 1); the small point's stays 2."""
    cube = box_ams(np.ones(3))
    res = exact_containment(cube, [[0.5, 0.0, 0.0], [big, big, big]], [1.0] * 3)
    assert math.isclose(res.disturbance_scale, 1.0 / big, rel_tol=4e-16)
    assert math.isclose(res.required_scale, 1.0 / (big + 1.0), rel_tol=4e-16)
    assert res.point_scales[0] == 2.0
    assert math.isclose(res.point_scales[1], 1.0 / big, rel_tol=4e-16)
    assert res.outside_mask.tolist() == [False, True] and not res.controllable
    assert math.isclose(res.worst_point_violation, big - 1.0, rel_tol=4e-16)


def test_scaled_arithmetic_leaves_ordinary_scales_bit_identical():
    """Division by a power of two is exact: a set scaled by 2^40 has scales exactly 2^-40 times the unscaled ones."""
    ams = random_ams(3, 7, seed=3)
    pts = random_cloud(3, 40, seed=4) * 0.3
    w = np.array([0.05, 0.1, 0.07])
    a = exact_containment(ams, pts, w)
    b = exact_containment(ams, pts * 2.0**40, w * 2.0**40)
    assert b.required_scale == a.required_scale * 2.0**-40 and b.disturbance_scale == a.disturbance_scale * 2.0**-40
    assert a.required_binding.facet == b.required_binding.facet
