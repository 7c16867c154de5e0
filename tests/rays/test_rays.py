"""boundary_scale: known answers, every method against every other, named hard cases, errors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_set
from numpy.testing import assert_allclose

import alloc
from alloc import AttainableMomentSet, boundary_scale, solve_rays, uniform_directions
from alloc.errors import (
    DirectionError,
    FlatSetError,
    InputError,
    NonFiniteError,
    SetTooLargeError,
    ShapeError,
    SolverUnavailableError,
    UnknownMethodError,
)

EXACT = ("hrep", "triangles", "qhull", "lp:highs", "cvxpy:HIGHS", "scipy")
CLARABEL = ("lp:clarabel", "cvxpy:CLARABEL")
#: Geometric and HiGHS-based methods agree to this relative tolerance; Clarabel (interior point) to the next.
RTOL_EXACT = 1e-9
RTOL_CLARABEL = 1e-9  # proved answers: the same as every LP


def methods_for(ams: AttainableMomentSet) -> list[str]:
    names = list(alloc.available_methods())
    if ams.k != 3 or ams.is_flat:
        names.remove("triangles")
    if ams.is_flat:
        names.remove("qhull")
    return names


def rtol_of(method: str) -> float:
    return RTOL_CLARABEL if method in CLARABEL else RTOL_EXACT


@pytest.mark.parametrize("method", alloc.available_methods())
def test_unit_cube_diagonal_is_sqrt3(method):
    """B = I, limits ±1: λ along (1,1,1)/√3 is √3, along e_x it is 1."""
    ams = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    d = np.array([[1.0, 1.0, 1.0], [1.0, 0.0, 0.0], [0.0, -2.0, 0.0]])
    d[0] /= np.sqrt(3.0)
    assert_allclose(boundary_scale(ams, d, method=method), [np.sqrt(3.0), 1.0, 0.5], rtol=rtol_of(method))


@pytest.mark.parametrize("method", [m for m in alloc.available_methods() if m != "triangles"])
def test_square_known_values(method):
    """A 2-D square [-1, 1]^2: λ along (1, 1) is 1, along (1, 0.5) is 1."""
    ams = AttainableMomentSet(np.eye(2), -np.ones(2), np.ones(2))
    assert_allclose(boundary_scale(ams, [[1.0, 1.0], [1.0, 0.5], [-3.0, 0.0]], method=method), [1.0, 1.0, 1 / 3], rtol=rtol_of(method))


@pytest.mark.parametrize("method", [m for m in alloc.available_methods() if m != "triangles"])
def test_one_sided_rotor_pair_with_shifted_origin(method):
    """Two rotors u in [0, 1], B = [[1, 1], [1, -1]] (thrust, differential), origin at half thrust (1, 0)."""
    ams = AttainableMomentSet([[1.0, 1.0], [1.0, -1.0]], [0.0, 0.0], [1.0, 1.0], origin=[1.0, 0.0])
    d = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 1.0]]
    assert_allclose(boundary_scale(ams, d, method=method), [1.0, 1.0, 1.0, 1.0, 0.5], rtol=rtol_of(method))


@pytest.mark.parametrize("k,m", [(3, 4), (3, 6), (3, 8), (3, 12), (4, 5), (4, 8), (4, 12)])
def test_every_method_agrees_on_random_sets(k, m):
    """All methods against "lp:highs" on a random set with asymmetric limits, 60 directions."""
    ams = random_set(k, m, seed=1000 + 10 * k + m)
    d = uniform_directions(60, k, seed=m)
    ref = boundary_scale(ams, d, method="lp:highs")
    assert np.all(np.isfinite(ref)) and np.all(ref > 0)
    for method in methods_for(ams):
        got = boundary_scale(ams, d, method=method)
        assert_allclose(got, ref, rtol=rtol_of(method), err_msg=f"{method} k={k} m={m}")


def test_geometric_methods_agree_to_rounding_on_many_directions():
    """hrep, triangles and qhull are three independent exact computations: they agree to 1e-12."""
    ams = random_set(3, 10, seed=3)
    d = uniform_directions(20_000, 3, seed=4)
    hrep = boundary_scale(ams, d)
    assert_allclose(boundary_scale(ams, d, method="triangles"), hrep, rtol=1e-12)
    assert_allclose(boundary_scale(ams, d, method="qhull"), hrep, rtol=1e-12)


def test_degenerate_sets_against_lp(degenerate_set):
    """Named hard cases: every method against "lp:highs" and qhull."""
    name, ams = degenerate_set
    d = uniform_directions(80, ams.k, seed=9)
    ref = boundary_scale(ams, d, method="lp:highs")
    for method in methods_for(ams):
        assert_allclose(boundary_scale(ams, d, method=method), ref, rtol=rtol_of(method), err_msg=f"{name}: {method}")


def test_boundary_point_lies_on_the_boundary(degenerate_set):
    """origin + λ d is in the set, and origin + (1 + 1e-7) λ d is not."""
    name, ams = degenerate_set
    d = uniform_directions(500, ams.k, seed=10)
    lam = boundary_scale(ams, d)
    assert np.all(ams.contains(ams.origin + lam[:, None] * d)), name
    assert not np.any(ams.contains(ams.origin + (1 + 1e-7) * lam[:, None] * d, tol=0.0)), name


def test_flat_set_answers_zero_off_its_plane():
    """Rank-deficient B: λ = 0 for directions leaving range(B), exact values inside it, by every method."""
    B = np.array([[1.0, 0, 1, 2], [0, 1, 1, -1], [1, 1, 2, 1]])
    ams = AttainableMomentSet(B, -np.ones(4), np.ones(4))
    inside = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    leaving = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]])
    for method in methods_for(ams):
        assert_allclose(boundary_scale(ams, inside, method=method), [4.0, 3.0], rtol=rtol_of(method), err_msg=method)
        assert_allclose(boundary_scale(ams, leaving, method=method), 0.0, atol=1e-7, err_msg=method)


def test_flat_set_random_directions_in_plane_match_lp():
    rng = np.random.default_rng(5)
    B = rng.standard_normal((4, 7))
    B[3] = B[0] - 2 * B[1]  # rank 3 in R^4
    ams = AttainableMomentSet(B, -rng.random(7), rng.random(7) + 0.1)
    d = rng.standard_normal((40, 3)) @ ams.basis.T
    ref = boundary_scale(ams, d, method="lp:highs")
    assert np.all(ref > 0)
    assert_allclose(boundary_scale(ams, d), ref, rtol=1e-9)


def test_origin_on_boundary_gives_zero_outward():
    """Rotors idle (origin at u = 0, a vertex): λ = 0 for directions that leave, finite inward."""
    ams = AttainableMomentSet([[1.0, 1.0], [1.0, -1.0]], [0.0, 0.0], [1.0, 1.0])
    d = [[-1.0, 0.0], [1.0, 0.0], [1.0, 0.5], [1.0, 1.0], [0.0, 1.0]]
    for method in ("hrep", "qhull", "lp:highs", "scipy"):
        assert_allclose(boundary_scale(ams, d, method=method), [0.0, 2.0, 4 / 3, 1.0, 0.0], atol=1e-9, err_msg=method)


def test_triangles_with_origin_on_a_face():
    """The paper's solver keeps only facets facing the ray: from a face, inward rays are finite, outward 0."""
    ams = AttainableMomentSet(np.eye(3), np.zeros(3), np.ones(3), origin=[0.5, 0.5, 0.0])
    d = [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 1.0]]
    assert_allclose(boundary_scale(ams, d, method="triangles"), [1.0, 0.0, 0.5], atol=1e-12)


def test_solve_rays_reports_status_and_times_for_lp():
    ams = random_set(3, 6, seed=2)
    res = solve_rays(ams, uniform_directions(20, 3, seed=1), method="lp:highs")
    assert res.u.shape == (20, 6) and res.seconds.shape == (20,)
    assert np.all(res.status == "optimal")
    assert np.all(res.seconds > 0)
    assert_allclose(res.u @ ams.B.T, ams.origin + res.scale[:, None] * uniform_directions(20, 3, seed=1), atol=1e-9)


def test_highs_cold_start_matches_hot_start():
    ams = random_set(3, 8, seed=4)
    d = uniform_directions(200, 3, seed=2)
    hot = solve_rays(ams, d, method="lp:highs", warm_start=True).scale
    cold = solve_rays(ams, d, method="lp:highs", warm_start=False).scale
    assert_allclose(hot, cold, rtol=1e-12)


def test_large_problem_chunked():
    """k = 4, m = 16 (1,120 facets) and 200,000 directions: chunked, finite, and spot-checked against LP."""
    ams = random_set(4, 16, seed=6)
    assert ams.n_facets == 1120
    d = uniform_directions(200_000, 4, seed=3)
    lam = boundary_scale(ams, d)
    assert lam.shape == (200_000,) and np.all(np.isfinite(lam)) and np.all(lam > 0)
    pick = np.arange(0, 200_000, 20_000)
    assert_allclose(lam[pick], boundary_scale(ams, d[pick], method="lp:highs"), rtol=1e-9)


# --------------------------------------------------------------------------- errors
def test_unknown_method_lists_known_ones():
    ams = random_set(3, 4, seed=0)
    with pytest.raises(UnknownMethodError, match=r"unknown method 'simplex'; expected one of: hrep, triangles, qhull, lp:highs"):
        boundary_scale(ams, [1.0, 0.0, 0.0], method="simplex")


@pytest.mark.parametrize(
    "directions,error,pattern",
    [
        ([[1.0, 0.0]], ShapeError, r"directions must have shape \(n, 3\) for a set in R\^3; got shape \(1, 2\)"),
        ([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], DirectionError, r"directions row 0 has zero length"),
        ([[np.nan, 0.0, 1.0]], NonFiniteError, r"directions must be finite; found nan at index \(0, 0\)"),
        (np.zeros((0, 3)), ShapeError, r"directions is empty"),
        ([["a", "b", "c"]], ShapeError, r"directions must be an array of numbers"),
    ],
)
def test_direction_errors(directions, error, pattern):
    ams = random_set(3, 4, seed=0)
    with pytest.raises(error, match=pattern):
        boundary_scale(ams, directions)


def test_triangles_needs_three_dimensions():
    with pytest.raises(InputError, match=r"k = 4: use 'hrep'"):
        boundary_scale(random_set(4, 5, seed=0), [1.0, 0, 0, 0], method="triangles")


def test_flat_sets_rejected_by_triangles_and_qhull():
    B = np.array([[1.0, 0, 1, 2], [0, 1, 1, -1], [1, 1, 2, 1]])
    ams = AttainableMomentSet(B, -np.ones(4), np.ones(4))
    with pytest.raises(FlatSetError, match=r"flat \(rank 2 < 3\)"):
        boundary_scale(ams, [1.0, 0, 1], method="triangles")
    with pytest.raises(FlatSetError, match=r"flat \(rank 2 < 3\)"):
        boundary_scale(ams, [1.0, 0, 1], method="qhull")


def test_qhull_refuses_too_many_corners():
    ams = random_set(3, 21, seed=0)
    with pytest.raises(SetTooLargeError, match=r"m = 21 exceeds the limit of 20"):
        boundary_scale(ams, [1.0, 0, 0], method="qhull")


def test_not_a_set():
    with pytest.raises(InputError, match=r"ams must be an AttainableMomentSet; got ndarray"):
        boundary_scale(np.eye(3), [1.0, 0, 0])


def test_missing_solver_package_names_the_fix(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "clarabel", None)
    with pytest.raises(SolverUnavailableError, match=r"pip install clarabel"):
        boundary_scale(random_set(3, 4, seed=0), [1.0, 0, 0], method="lp:clarabel")


def test_qhull_and_triangles_from_a_boundary_origin_along_facets():
    """Named hard case 'boundary-origin-along-facet': rays along a facet through the origin are not stopped by it."""
    B = np.array([[2.0, -2, 1, 0], [-1, -1, -2, -1], [-1, 2, 2, -1]])
    ams = AttainableMomentSet(B, np.zeros(4), np.ones(4), origin=np.zeros(3))
    ref = boundary_scale(ams, B.T, method="lp:highs")
    assert_allclose(ref, 1.0, rtol=1e-9)
    assert_allclose(boundary_scale(ams, B.T, method="qhull"), ref, rtol=1e-9)
    assert_allclose(boundary_scale(ams, B.T, method="hrep"), ref, rtol=1e-9)
    R = np.array([[0.8, 0.6, 0], [-0.6, 0.8, 0], [0, 0, 1]])
    B = R @ np.array([[1, 0.3, 0.1], [0.2, 1, 0.4], [0.1, 0.5, 1]])
    vertex = AttainableMomentSet(B, -np.ones(3), np.ones(3), origin=-B.sum(axis=1))  # origin at the vertex B u_min
    for method in ("triangles", "qhull", "hrep"):
        assert_allclose(boundary_scale(vertex, B.T, method=method), 2.0, rtol=1e-9, err_msg=method)


@pytest.mark.parametrize("scale", [1e-6, 1e6])
def test_lp_methods_are_scale_invariant(scale):
    """Sets of size 1e-6 and 1e6: every LP method agrees with hrep to its tolerance, none reports a false optimum."""
    ams = AttainableMomentSet(np.random.default_rng(0).standard_normal((3, 6)) * scale, -np.ones(6), np.ones(6))
    d = uniform_directions(40, 3, seed=1)
    ref = boundary_scale(ams, d)
    for method in [m for m in alloc.available_methods() if m not in ("hrep", "triangles", "qhull")]:
        res = solve_rays(ams, d, method=method)
        assert np.all(res.status == "optimal"), method
        assert_allclose(res.scale, ref, rtol=rtol_of(method), err_msg=method)


# ------------------------------------------------------------------------ solve_rays' statuses
def test_solve_rays_defaults_to_hrep():
    cube = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    res = solve_rays(cube, [[1.0, 1.0, 1.0]])
    assert res.method == "hrep"
    assert res.scale[0] == pytest.approx(1.0, rel=1e-15) and res.status[0] == "optimal"


def test_geometric_answers_are_optimal_and_a_non_finite_one_is_failed(monkeypatch):
    """solve_rays: every finite geometric λ has status "optimal"; a method that returns inf or NaN for a
    direction gets status "failed" and λ NaN there (the contract of RayResult)."""
    from dataclasses import replace

    import alloc.rays.solve as solve_module

    cube = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    res = solve_rays(cube, [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]], method="hrep")
    assert res.status.tolist() == ["optimal", "optimal"] and res.status.dtype.kind == "U"
    assert_allclose(res.scale, [1.0, 0.5], rtol=1e-15)
    record = solve_module.get_method("hrep")
    broken = replace(record, scale=lambda ams, d: np.array([1.0, np.inf, np.nan]))
    monkeypatch.setattr(solve_module, "get_method", lambda name: broken)
    res = solve_rays(cube, np.eye(3), method="hrep")
    assert res.status.tolist() == ["optimal", "failed", "failed"]
    assert res.scale[0] == 1.0 and np.isnan(res.scale[1]) and np.isnan(res.scale[2])
