"""The paper's triangles solver on its own qhull triangulation: known answers, hrep and exact-arithmetic agreement,
the origin-in-triangle test shown to carry the answer, boundary origins, errors, hypothesis properties."""

from __future__ import annotations

import itertools
from fractions import Fraction
from functools import cache

import numpy as np
import pytest
from conftest import hull_triangles_of, random_set
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.spatial import ConvexHull

from alloc.errors import (
    DirectionError,
    FlatSetError,
    InputError,
    NonFiniteError,
    OriginOutsideError,
    SetTooLargeError,
    ShapeError,
)
from alloc.geometry import AttainableMomentSet, uniform_directions
from alloc.geometry import triangles as pt
from alloc.geometry.hull import box_corners
from alloc.rays import boundary_scale

#: Relative agreement required with the closed-form H-representation solver (brief: 1e-12).
RTOL_HREP = 1e-12
#: Relative agreement required with exact rational arithmetic on the same float inputs.
RTOL_EXACT = 1e-13

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


# ------------------------------------------------------------------ helpers
def probe_directions(ams: AttainableMomentSet, tris: np.ndarray, n_uniform: int = 500, seed: int = 1) -> np.ndarray:
    """Uniform directions plus the hard ones: through every hull vertex, edge midpoint and triangle centroid."""
    return np.concatenate(
        [
            uniform_directions(n_uniform, 3, seed=seed),
            ams.vertices - ams.origin,
            tris.reshape(-1, 3),
            (tris[:, 0] + tris[:, 1]) / 2,
            (tris[:, 1] + tris[:, 2]) / 2,
            (tris[:, 2] + tris[:, 0]) / 2,
            tris.mean(axis=1),
        ]
    )


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def exact_scale(ams: AttainableMomentSet, directions: np.ndarray) -> np.ndarray:
    """λ in exact rational arithmetic on the set's float data (B, limits, origin and directions taken as exact).

    Every facet normal of a 3-D zonotope is the cross product of two generators;
    with all such pairs (and both signs) the H-representation is complete, so
    ``λ = min over facing planes of b / (n . d)`` is exact.  Rounded to float once.
    """
    B, lo, hi, o = ams.B, ams.u_min, ams.u_max, ams.origin
    m = B.shape[1]
    G = [
        [Fraction(float(B[r, j])) * (Fraction(float(hi[j])) - Fraction(float(lo[j]))) / 2 for r in range(3)]
        for j in range(m)
    ]
    c = [
        sum(Fraction(float(B[r, j])) * (Fraction(float(hi[j])) + Fraction(float(lo[j]))) / 2 for j in range(m))
        - Fraction(float(o[r]))
        for r in range(3)
    ]
    planes = []
    for i, j in itertools.combinations(range(m), 2):
        a, b = G[i], G[j]
        n = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        if not any(n):
            continue
        for sign in (1, -1):
            ns = [sign * x for x in n]
            offset = sum(ns[r] * c[r] for r in range(3)) + sum(abs(sum(ns[r] * g[r] for r in range(3))) for g in G)
            planes.append((ns, offset))
    out = []
    for row in directions:
        dd = [Fraction(float(x)) for x in row]
        best = None
        for ns, offset in planes:
            nd = sum(ns[r] * dd[r] for r in range(3))
            if nd > 0 and (best is None or offset / nd < best):
                best = offset / nd
        out.append(float(best))
    return np.array(out)


def needle_set(eps: float) -> AttainableMomentSet:
    """Columns 0 and 1 of B parallel to within ``eps``: the facet they span is a needle of width ~eps."""
    rng = np.random.default_rng(3)
    B = rng.standard_normal((3, 7))
    B[:, 1] = B[:, 0] + eps * rng.standard_normal(3)
    u_min = -rng.random(7) - 0.1
    u_max = rng.random(7) + 0.1
    return AttainableMomentSet(B, u_min, u_max, origin=B @ (u_min + (u_max - u_min) * rng.uniform(0.3, 0.7, 7)))


# ------------------------------------------------------------ known answers
def test_unit_cube_known_values():
    """B = I, limits ±1: λ along (1,1,1)/√3 is √3 (a vertex), along e_x 1, along -2 e_y 0.5, along -e_x 1."""
    tris = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    assert tris.shape == (12, 3, 3)  # six square faces, two triangles each
    d = np.array(
        [
            [1, 1, 1] / np.sqrt(3.0),
            [1.0, 0, 0],
            [0, -2.0, 0],
            [-1.0, 0, 0],
            [-1.0, 1e-17, 0],
            [1.0, 1.0, 1.0],
            [1.0, 0.5, 0.25],
        ]
    )
    assert_allclose(pt.ray_scale_paper_triangles(tris, d), [np.sqrt(3.0), 1.0, 0.5, 1.0, 1.0, 1.0, 1.0], rtol=1e-15)


def test_box_with_offset_origin():
    """B = I, u in [0, 1]^3, origin (0.25, 0.5, 0.5): λ(e_x) = 0.75, λ(-e_x) = 0.25, λ(-e_x - e_y) = 0.25."""
    tris = pt.hull_triangles(np.eye(3), np.zeros(3), np.ones(3), [0.25, 0.5, 0.5])
    d = [[1.0, 0, 0], [-1.0, 0, 0], [-1.0, -1.0, 0], [0, 0, 4.0]]
    assert_allclose(pt.ray_scale_paper_triangles(tris, d), [0.75, 0.25, 0.25, 0.125], rtol=1e-15)


def test_every_boundary_point_of_the_triangulation_has_scale_one():
    """Vertices, edge midpoints and centroids of the triangles lie on the boundary: λ = 1 for each, to 1e-13."""
    ams = random_set(3, 9, seed=11)
    tris = hull_triangles_of(ams)
    d = np.concatenate([tris.reshape(-1, 3), (tris[:, 0] + tris[:, 1]) / 2, tris.mean(axis=1)])
    assert_allclose(pt.ray_scale_paper_triangles(tris, d), 1.0, rtol=1e-13)


def test_volume_of_the_triangulation_is_the_zonotope_volume():
    """Σ P1 . (e1 x e2) / 6 over outward triangles is the volume, equal to the closed form 2^k Σ |det G_S|."""
    for m in (3, 6, 10):
        ams = random_set(3, m, seed=m)
        tris = hull_triangles_of(ams)
        vol = np.sum(np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]))) / 6
        assert_allclose(vol, ams.volume, rtol=1e-13, err_msg=f"m={m}")


def test_triangles_are_outward_and_support_every_corner():
    """Each triangle's plane has the origin inside and every mapped box corner on or below it."""
    ams = random_set(3, 8, seed=4)
    tris = hull_triangles_of(ams)
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    n = np.cross(e1, e2)
    n /= np.linalg.norm(n, axis=1)[:, None]
    offsets = np.einsum("ij,ij->i", n, tris[:, 0])
    assert np.all(offsets > 0)
    corners = box_corners(ams.u_min, ams.u_max) @ ams.B.T - ams.origin
    assert np.max(corners @ n.T - offsets) <= 1e-13 * ams.size


# ----------------------------------------------------------------- rotation
def test_rodrigues_rotates_onto_x_including_the_singular_direction():
    """R q = e_x, R orthogonal with det +1, for random q and for q at and next to -e_x (the formula's 1/(1+c))."""
    special = np.array(
        [
            [1.0, 0, 0],
            [-1.0, 0, 0],
            [0, 1.0, 0],
            [0, -1.0, 0],
            [0, 0, 1.0],
            [0, 0, -1.0],
            [0.0, 0.6, 0.8],
            [-1.0, 1e-9, 0],
            [-1.0, 0, 1e-13],
            [-1.0, 1e-17, -1e-17],
            [-1e-300, 1.0, 0],
        ]
    )
    q = np.concatenate([special, uniform_directions(1000, 3, seed=2)])
    q /= np.linalg.norm(q, axis=1)[:, None]
    R = pt.rodrigues_to_x(q)
    assert_allclose(np.einsum("nij,nj->ni", R, q), np.tile([1.0, 0, 0], (q.shape[0], 1)), atol=2e-16 * 4)
    assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-15)
    assert_allclose(np.linalg.det(R), 1.0, atol=1e-15)


def test_rodrigues_is_the_papers_formula_away_from_the_singularity():
    """For q . e_x > 0 the rotation is exactly I + [v]x + [v]x^2 / (1 + c), v = q x e_x (equation 6's R)."""
    q = uniform_directions(200, 3, seed=5)
    q = q[q[:, 0] > 0]
    v = np.cross(q, [1.0, 0, 0])
    K = np.zeros((q.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K = K - K.transpose(0, 2, 1)
    literal = np.eye(3) + K + K @ K / (1 + q[:, 0])[:, None, None]
    assert_allclose(pt.rodrigues_to_x(q), literal, atol=1e-15)


# ------------------------------------------------------------ vs hrep, exact
@pytest.mark.parametrize("m", range(3, 13))
def test_agrees_with_hrep_on_random_sets(m):
    """k = 3, m = 3..12, two seeds each: uniform directions and every vertex / edge-midpoint / centroid ray, to 1e-12."""
    for seed in (m, 100 + m):
        ams = random_set(3, m, seed=seed)
        tris = hull_triangles_of(ams)
        d = probe_directions(ams, tris)
        got = pt.ray_scale_paper_triangles(tris, d)
        ref = boundary_scale(ams, d, method="hrep")
        assert np.all(np.isfinite(got))
        assert_allclose(got, ref, rtol=RTOL_HREP, atol=0.0, err_msg=f"m={m}, seed={seed}")


def test_named_hard_cases_against_hrep_and_exact_arithmetic(degenerate_set):
    """Named hard cases of tests/conftest.py in R^3 (parallel, antiparallel, coplanar, zero, integer, near-parallel).

    Uniform directions agree with hrep to 1e-12; all rays, including those through vertices, edges and the
    1e-9 sliver facet, agree with exact rational arithmetic to 1e-13.  (On rays through that sliver hrep
    itself is off the exact answer by ~1e-10: the normal g_0 x g_1 of two columns parallel to 1e-9 keeps
    only ~7 digits.)
    """
    name, ams = degenerate_set
    if ams.k != 3:
        pytest.skip("the paper's solver is 3-D")
    tris = hull_triangles_of(ams)
    d_uniform = uniform_directions(2000, 3, seed=9)
    assert_allclose(
        pt.ray_scale_paper_triangles(tris, d_uniform),
        boundary_scale(ams, d_uniform),
        rtol=RTOL_HREP,
        atol=0.0,
        err_msg=name,
    )
    d = probe_directions(ams, tris, n_uniform=60, seed=9)
    got = pt.ray_scale_paper_triangles(tris, d)
    assert_allclose(got, exact_scale(ams, d), rtol=RTOL_EXACT, atol=0.0, err_msg=name)
    if name != "near-parallel-1e-9":
        assert_allclose(got, boundary_scale(ams, d), rtol=RTOL_HREP, atol=0.0, err_msg=name)


@pytest.mark.parametrize("eps", [1e-4, 1e-6, 1e-8, 1e-10])
def test_needle_facets_against_exact_arithmetic(eps):
    """Two columns parallel to eps: rays through the needle triangles are exact to 1e-13 (hrep: up to 6e-10 off).

    This is the case the distance form of the edge tolerance and the normal taken
    orthogonal to the longest edge exist for.
    """
    ams = needle_set(eps)
    tris = hull_triangles_of(ams)
    d = probe_directions(ams, tris, n_uniform=100, seed=1)
    assert_allclose(pt.ray_scale_paper_triangles(tris, d), exact_scale(ams, d), rtol=RTOL_EXACT, atol=0.0)


def test_vertex_sources_agree():
    """Corners, pruned Minkowski sums and the set's closed-form vertices give the same λ (generic sets)."""
    for m in (4, 7, 12):
        ams = random_set(3, m, seed=20 + m)
        d = uniform_directions(500, 3, seed=m)
        corners = hull_triangles_of(ams, vertices="corners")
        mink = hull_triangles_of(ams, vertices="minkowski")
        assert corners.shape == mink.shape
        lam = pt.ray_scale_paper_triangles(corners, d)
        assert_allclose(pt.ray_scale_paper_triangles(mink, d), lam, rtol=1e-14, err_msg=f"m={m}")
        assert_allclose(
            pt.ray_scale_paper_triangles(hull_triangles_of(ams, vertices="ams"), d), lam, rtol=RTOL_HREP, err_msg=f"m={m}"
        )


@pytest.mark.parametrize("m", [16, 24])
def test_many_effectors_use_pruned_minkowski_sums(m):
    """m > 12: vertices="auto" avoids the 2^m corners and still agrees with hrep to 1e-12."""
    ams = random_set(3, m, seed=m)
    tris = hull_triangles_of(ams)
    assert tris.shape[0] == 2 * 2 * m * (m - 1) // 2  # generic: m (m - 1) parallelograms, two triangles each
    d = uniform_directions(1000, 3, seed=3)
    assert_allclose(pt.ray_scale_paper_triangles(tris, d), boundary_scale(ams, d), rtol=RTOL_HREP, atol=0.0)


def test_chunking_does_not_change_the_answer(monkeypatch):
    """Blocks of 3 directions give the answers of one block (the loop over blocks is exact bookkeeping)."""
    ams = random_set(3, 6, seed=8)
    tris = hull_triangles_of(ams)
    d = probe_directions(ams, tris, n_uniform=200)
    whole = pt.trace_paper_triangles(tris, d)
    monkeypatch.setattr(pt, "CHUNK_ELEMENTS", 3 * tris.shape[0])
    parts = pt.trace_paper_triangles(tris, d)
    assert_allclose(parts.scale, whole.scale, rtol=1e-15)
    np.testing.assert_array_equal(parts.triangle, whole.triangle)


# ------------------------------------------- the origin-in-triangle test
def test_selected_triangle_holds_the_exit_point():
    """For each ray, the triangle chosen by equation 7 contains origin + λ d in 3-D.

    The exit point X = t q is written as P1 + a (P2 - P1) + b (P3 - P1) + h n:
    h = 0 (on the plane), a, b >= 0, a + b <= 1 (inside), and (a, b) equal
    equation 7's (u, v) (a projection along q keeps barycentric coordinates).
    """
    ams = random_set(3, 8, seed=6)
    tris = hull_triangles_of(ams)
    d = probe_directions(ams, tris, n_uniform=300)
    tr = pt.trace_paper_triangles(tris, d)
    assert np.all(tr.triangle >= 0)
    sel = tris[tr.triangle]
    e1, e2 = sel[:, 1] - sel[:, 0], sel[:, 2] - sel[:, 0]
    n = np.cross(e1, e2)
    X = tr.t[:, None] * d / np.linalg.norm(d, axis=1)[:, None]
    coef = np.linalg.solve(np.stack([e1, e2, n], axis=2), (X - sel[:, 0])[:, :, None])[:, :, 0]
    tol = 1e-12
    assert np.all(np.abs(coef[:, 2] * np.linalg.norm(n, axis=1)) <= 1e-13 * ams.size)
    assert np.all(coef[:, 0] >= -tol) and np.all(coef[:, 1] >= -tol) and np.all(coef[:, 0] + coef[:, 1] <= 1 + tol)
    assert_allclose(tr.u, coef[:, 0], atol=1e-9)
    assert_allclose(tr.v, coef[:, 1], atol=1e-9)
    # Uniform rays pass equation 7 for exactly one facing triangle: the first stage decides them.
    assert np.mean(tr.exact_pass[:300]) > 0.99


def test_other_facing_triangles_give_a_different_t():
    """The choice carries the answer: some facing triangle that fails equation 7 has a plane crossed elsewhere."""
    ams = random_set(3, 8, seed=6)
    tris = hull_triangles_of(ams)
    d = uniform_directions(200, 3, seed=12)
    tr = pt.trace_paper_triangles(tris, d)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    mn = d @ n.T
    t_all = np.where(mn > 1e-13, np.einsum("ij,ij->i", n, tris[:, 0])[None, :] / mn, np.inf)
    # Leave out the selected triangle's own facet (the other half of its parallelogram shares its plane).
    same_plane = n[tr.triangle] @ n.T > 1 - 1e-12
    t_all[same_plane] = np.inf
    # The exit plane is crossed first (convexity), the plane of every other facing facet strictly later.
    assert np.all(t_all.min(axis=1) > tr.t * (1 + 1e-9))
    assert np.all(np.sum(np.isfinite(t_all), axis=1) >= 3)  # several facing candidates per ray


def test_bypassing_the_origin_in_triangle_test_gives_wrong_answers(monkeypatch):
    """Equation 7 replaced by 'every facing triangle encloses the origin' -> λ wrong on most rays.

    Unlike a minimum over facing planes (the H-representation formula, where the
    test changes nothing), here the test selects the plane: without it the
    answer is the plane of an arbitrary facing triangle.
    """
    ams = random_set(3, 8, seed=6)
    tris = hull_triangles_of(ams)
    d = uniform_directions(400, 3, seed=13)
    ref = boundary_scale(ams, d)
    assert_allclose(pt.ray_scale_paper_triangles(tris, d), ref, rtol=RTOL_HREP)

    def everything_encloses(*args: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        one = np.ones_like(args[0])
        return one, one, one

    monkeypatch.setattr(pt, "_eq7_numerators", everything_encloses)
    mutated = pt.ray_scale_paper_triangles(tris, d)
    wrong = np.abs(mutated / ref - 1) > 1e-3
    assert np.mean(wrong) > 0.5, f"only {np.mean(wrong):.0%} of rays changed"
    # A concrete ray: the bypass answers a facing plane crossed beyond the boundary.
    i = int(np.argmax(np.abs(mutated / ref - 1)))
    assert mutated[i] > ref[i] * 1.01


# -------------------------------------------------------- boundary origins
def test_origin_on_a_face():
    """Unit box, origin on its face z = 0: inward rays finite, outward λ = 0, oblique inward 0.5."""
    tris = pt.hull_triangles(np.eye(3), np.zeros(3), np.ones(3), [0.5, 0.5, 0.0])
    assert_allclose(
        pt.ray_scale_paper_triangles(tris, [[0, 0, 1.0], [0, 0, -1.0], [1.0, 0, 1.0], [1.0, 0, -1e-3]]),
        [1.0, 0.0, 0.5, 0.0],
        atol=1e-15,
    )


def test_origin_at_a_vertex_idle_rotors():
    """Origin at the vertex B u_min (idle rotors): λ = 2 along each column, 0 outward, agrees with hrep."""
    R = np.array([[0.8, 0.6, 0], [-0.6, 0.8, 0], [0, 0, 1]])
    B = R @ np.array([[1, 0.3, 0.1], [0.2, 1, 0.4], [0.1, 0.5, 1]])
    ams = AttainableMomentSet(B, -np.ones(3), np.ones(3), origin=-B.sum(axis=1))
    tris = hull_triangles_of(ams)
    assert_allclose(pt.ray_scale_paper_triangles(tris, B.T), 2.0, rtol=1e-14)
    assert_allclose(pt.ray_scale_paper_triangles(tris, -B.T), 0.0, atol=0.0)
    d = uniform_directions(2000, 3, seed=3)
    assert_allclose(pt.ray_scale_paper_triangles(tris, d), boundary_scale(ams, d), rtol=1e-12, atol=1e-15)


def test_boundary_origin_along_facets():
    """Named hard case 'boundary-origin-along-facet': columns from a vertex origin run along facets; λ = 1."""
    B = np.array([[2.0, -2, 1, 0], [-1, -1, -2, -1], [-1, 2, 2, -1]])
    ams = AttainableMomentSet(B, np.zeros(4), np.ones(4), origin=np.zeros(3))
    tris = hull_triangles_of(ams)
    assert_allclose(pt.ray_scale_paper_triangles(tris, B.T), 1.0, rtol=1e-14)
    d = uniform_directions(2000, 3, seed=4)
    assert_allclose(pt.ray_scale_paper_triangles(tris, d), boundary_scale(ams, d), rtol=1e-12, atol=1e-15)


def test_origin_outside_is_refused_like_the_set():
    """Outside by 1e-6 of the size: OriginOutsideError here and in AttainableMomentSet; 1e-12 outside: accepted by both."""
    B = np.eye(3)
    with pytest.raises(OriginOutsideError, match="outside the set by"):
        pt.hull_triangles(B, -np.ones(3), np.ones(3), [1.0 + 1e-6, 0, 0])
    with pytest.raises(OriginOutsideError):
        AttainableMomentSet(B, -np.ones(3), np.ones(3), origin=[1.0 + 1e-6, 0, 0])
    AttainableMomentSet(B, -np.ones(3), np.ones(3), origin=[1.0 + 1e-12, 0, 0])
    tris = pt.hull_triangles(B, -np.ones(3), np.ones(3), [1.0 + 1e-12, 0, 0])
    assert_allclose(pt.ray_scale_paper_triangles(tris, [[1.0, 0, 0], [-1.0, 0, 0]]), [0.0, 2.0], atol=1e-11)
    with pytest.raises(OriginOutsideError, match="triangulated set"):
        pt.ray_scale_paper_triangles(pt.hull_triangles(B, -np.ones(3), np.ones(3)) - [1.5, 0, 0], [[1.0, 0, 0]])


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize(
    ("args", "error", "pattern"),
    [
        ((np.ones((4, 5)), -np.ones(5), np.ones(5)), ShapeError, "expected 3"),
        ((np.ones((2, 5)), -np.ones(5), np.ones(5)), ShapeError, "expected 3"),
        ((np.eye(3), -np.ones(2), np.ones(3)), ShapeError, "u_min has length 2; expected 3"),
        ((np.eye(3), np.ones(3), -np.ones(3)), InputError, "u_min must not exceed u_max"),
        (
            (np.array([[1.0, 0, np.nan], [0, 1, 0], [0, 0, 1]]), -np.ones(3), np.ones(3)),
            NonFiniteError,
            "B must be finite",
        ),
        ((np.array([[1.0, 0, 1], [0, 1, 1], [1, 1, 2]]), -np.ones(3), np.ones(3)), FlatSetError, "rank 2 < 3"),
        ((np.eye(3), np.zeros(3), np.array([1.0, 1.0, 0.0])), FlatSetError, "flat"),
    ],
)
def test_hull_triangles_errors(args, error, pattern):
    with pytest.raises(error, match=pattern):
        pt.hull_triangles(*args)


def test_input_error_is_raised_for_k_other_than_3():
    """k must be 3 in every entry point, as an InputError."""
    tris = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    with pytest.raises(InputError, match="expected 3"):
        pt.hull_triangles(np.ones((4, 6)), -np.ones(6), np.ones(6))
    with pytest.raises(InputError, match=r"R\^4"):
        pt.ray_scale_paper_triangles(np.zeros((12, 3, 4)), np.ones((1, 4)))
    with pytest.raises(InputError, match=r"shape \(n, 3\)"):
        pt.ray_scale_paper_triangles(tris, np.ones((2, 4)))
    with pytest.raises(InputError, match="k = 4"):
        pt.paper_triangles_scale(
            AttainableMomentSet(np.ones((4, 6)) + np.eye(4, 6), -np.ones(6), np.ones(6)), np.ones(4)
        )


def test_solver_input_errors():
    tris = pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3))
    with pytest.raises(DirectionError, match="zero length"):
        pt.ray_scale_paper_triangles(tris, [[1.0, 0, 0], [0, 0, 0]])
    with pytest.raises(NonFiniteError):
        pt.ray_scale_paper_triangles(tris, [[np.inf, 0, 0]])
    with pytest.raises(ShapeError, match=r"\(T, 3, 3\)"):
        pt.ray_scale_paper_triangles(tris[:, :2], [[1.0, 0, 0]])
    bad = tris.copy()
    bad[0, 2] = bad[0, 1]
    with pytest.raises(InputError, match="zero area"):
        pt.ray_scale_paper_triangles(bad, [[1.0, 0, 0]])
    with pytest.raises(InputError, match="vertices must be one of"):
        pt.hull_triangles(np.eye(3), -np.ones(3), np.ones(3), vertices="qhull")
    with pytest.raises(SetTooLargeError, match="m = 21"):
        pt.hull_triangles(np.ones((3, 21)) + np.eye(3, 21), -np.ones(21), np.ones(21), vertices="corners")


def test_paper_triangles_scale_caches_on_the_set():
    """The triangulation is built once per set under the key 'paper_triangles'."""
    ams = random_set(3, 7, seed=2)
    d = uniform_directions(50, 3, seed=1)
    lam = pt.paper_triangles_scale(ams, d)
    cached = ams.derived("paper_triangles", lambda: pytest.fail("not cached"))
    assert cached.shape[1:] == (3, 3)
    assert_allclose(pt.paper_triangles_scale(ams, d), lam, rtol=0)
    assert_allclose(lam, boundary_scale(ams, d), rtol=RTOL_HREP)
    with pytest.raises(InputError, match="AttainableMomentSet"):
        pt.paper_triangles_scale("not a set", d)
    flat = AttainableMomentSet(np.array([[1.0, 0, 1], [0, 1, 1], [1, 1, 2]]), -np.ones(3), np.ones(3))
    with pytest.raises(FlatSetError, match="flat"):
        pt.paper_triangles_scale(flat, d)


# -------------------------------------------------------------- properties
@cache
def _case(m: int, seed: int) -> tuple[AttainableMomentSet, np.ndarray, np.ndarray]:
    ams = random_set(3, m, seed=seed)
    tris = hull_triangles_of(ams)
    hull = ConvexHull(box_corners(ams.u_min, ams.u_max) @ ams.B.T - ams.origin)
    return ams, tris, hull.equations


directions_3d = st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-3)


@SETTINGS
@given(st.integers(3, 10), st.integers(0, 20), directions_3d, st.floats(1e-3, 1e3))
def test_property_homogeneous(m, seed, d, c):
    """λ(c d) = λ(d) / c for c in [1e-3, 1e3]: λ is in units of the direction's length."""
    _, tris, _ = _case(m, seed)
    lam = pt.ray_scale_paper_triangles(tris, [d, tuple(c * x for x in d)])
    assert_allclose(lam[1], lam[0] / c, rtol=1e-13)


@SETTINGS
@given(st.integers(3, 10), st.integers(0, 20), directions_3d)
def test_property_exit_point_is_on_qhull_boundary(m, seed, d):
    """origin + λ d lies on the hull: the largest qhull facet residual n . x + b is 0 to 1e-13 of the set's size."""
    ams, tris, equations = _case(m, seed)
    lam = pt.ray_scale_paper_triangles(tris, [d])[0]
    x = lam * np.asarray(d)
    residual = float(np.max(equations[:, :3] @ x + equations[:, 3]))
    assert abs(residual) <= 1e-13 * ams.size
