"""Exact containment (support functions, containment scales, certificates) and the searched worst direction."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet, boundary_scale, uniform_directions
from alloc.controllability.containment import (
    OUTSIDE_TOL,
    containment_scale,
    exact_containment,
    margin_parts,
    support_of_box,
    support_of_points,
    worst_margin_direction,
)
from alloc.errors import InputError, NonFiniteError, OriginOutsideError, ShapeError
from alloc.geometry.hull import PointHull

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


def random_ams(k: int, m: int, seed: int) -> AttainableMomentSet:
    """A random zonotope with asymmetric limits and its origin at a random interior point."""
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((k, m))
    u_min = -rng.random(m) - 0.05
    u_max = rng.random(m) + 0.1
    origin = B @ (u_min + (u_max - u_min) * rng.uniform(0.3, 0.7, m))
    return AttainableMomentSet(B, u_min, u_max, origin=origin)


def random_cloud(k: int, p: int, seed: int, spread: float = 0.8) -> np.ndarray:
    """p random points around the origin (the origin itself is row 0)."""
    rng = np.random.default_rng(seed)
    return np.vstack([np.zeros(k), spread * rng.standard_normal((p - 1, k)) * rng.uniform(0.3, 1.0, k)])


def box_ams(half: np.ndarray) -> AttainableMomentSet:
    """The box ``|x_i| <= half_i`` as an AMS (B = diag(half), u in [-1, 1]), origin 0: facets ±e_i, offsets half_i."""
    k = half.size
    return AttainableMomentSet(np.diag(half), -np.ones(k), np.ones(k))


def box_corners(half: np.ndarray) -> np.ndarray:
    return np.array(list(itertools.product(*[(-h, h) for h in half])))


# ----------------------------------------------------------------------------- support functions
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


# ----------------------------------------------------------------------------- containment_scale
def test_containment_scale_known_values():
    n = np.eye(2)
    assert containment_scale(n, [1.0, 2.0], [0.5, 4.0]) == (0.5, 1)
    assert containment_scale(n, [1.0, 2.0], [0.0, -1.0]) == (math.inf, -1)  # nothing reaches out
    assert containment_scale(n, [0.0, 2.0], [1e-3, 4.0]) == (0.0, 0)  # zero offset, facing: exactly 0
    assert containment_scale(n, [0.0, 2.0], [0.0, 4.0]) == (0.5, 1)  # zero offset, not facing: ignored
    assert containment_scale(n, [0.0, 2.0], [1e-15, 4.0], support_tol=1e-13) == (0.5, 1)


def test_containment_scale_negative_offset_is_origin_outside():
    with pytest.raises(OriginOutsideError, match=r"offsets\[1\] is -0.25 < 0"):
        containment_scale(np.eye(2), [1.0, -0.25], [1.0, 1.0])
    with pytest.raises(ShapeError, match="support has length 3; expected 2"):
        containment_scale(np.eye(2), [1.0, 1.0], [1.0, 1.0, 1.0])


# ----------------------------------------------------------------------------- exact_containment: known answers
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


# ----------------------------------------------------------------------------- exact zeros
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


# ----------------------------------------------------------------------------- properties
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


# ----------------------------------------------------------------------------- margins and the worst direction
def small_case(k: int, seed: int) -> tuple[AttainableMomentSet, PointHull, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    ams = random_ams(k, k + 3, seed)
    pts = random_cloud(k, 12, seed + 1, spread=0.6)
    return ams, PointHull(pts, np.zeros(k)), rng.uniform(0.05, 0.3, k), rng.uniform(0.5, 3.0, k)


def test_margin_parts_match_the_ray_solvers():
    ams, hull, w, _ = small_case(3, 50)
    d = uniform_directions(500, 3, seed=1) * [1.0, 5.0, 0.2]
    m, a_d, a_m, a_a = margin_parts(ams, hull, w, d)
    assert_allclose(a_a, boundary_scale(ams, d), rtol=1e-13)
    assert_allclose(a_d, hull.ray_scale(d), rtol=1e-13)
    assert_allclose(a_m, 1.0 / np.max(np.abs(d / w), axis=1), rtol=1e-15)
    assert_allclose(m, (a_a - a_d - a_m) / a_a, rtol=1e-13, atol=1e-15)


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


def test_worst_direction_input_errors():
    ams, hull, w, scales = small_case(3, 90)
    with pytest.raises(InputError, match="hull must be an alloc.geometry.hull.PointHull; got ndarray"):
        worst_margin_direction(ams, np.eye(3), w, scales)
    with pytest.raises(ShapeError, match=r"hull lives in R\^2; expected R\^3"):
        worst_margin_direction(ams, PointHull(random_cloud(2, 5, 1), np.zeros(2)), w, scales)
    with pytest.raises(InputError, match=r"scales\[0\] is -1.0"):
        worst_margin_direction(ams, hull, w, [-1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="n_start must be an integer >= 1; got 0"):
        worst_margin_direction(ams, hull, w, scales, n_start=0)
    with pytest.raises(ShapeError, match=r"start_directions must have shape \(n, 3\)"):
        worst_margin_direction(ams, hull, w, scales, start_directions=np.ones((2, 2)))
    with pytest.raises(ShapeError, match="channels has 2 names; expected 3"):
        worst_margin_direction(ams, hull, w, scales, n_start=50).to_dict(channels=("a", "b"))


# ----------------------------------------------------------------------------- the reference vehicle
@pytest.fixture(scope="module")
def evtol8():
    from alloc.aircraft import load_plant
    from alloc.controllability.rms import analyse

    r = analyse(load_plant("evtol8"))
    req = r.requirements
    limits = np.array([req.maneuver[c] for c in r.channels])
    scales = np.array([req.scales[c] for c in r.channels])
    return r, limits, scales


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
    from alloc.controllability.rms import _channel_values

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
