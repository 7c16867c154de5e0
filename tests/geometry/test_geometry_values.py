"""Values and contracts of the geometry kernels that mutation testing found unguarded.

Each test proves a value or a documented rule (tolerances, tie-breaks, dtypes,
messages that name the argument); the mutants each one kills are listed in
tools/mutation.md.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet
from alloc.errors import InputError, ShapeError
from alloc.geometry import kernels
from alloc.geometry.hull import box_corners
from alloc.geometry.kernels import kernel_backend, ray_scale_fused, ray_scale_tiled
from alloc.geometry.zonotope import (
    ray_scale_hrep,
    ray_scale_hrep_numpy,
    zonotope_volume,
)

SQUARE = (np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]), np.array([0.0, 1.0, 1.0, 1.0]))
"""The square [-1, 1]² seen from (1, 0)'s neighbour: facet 0 (x <= 0) passes through the start point."""

RAY_FUNCTIONS = {
    "hrep-numpy": ray_scale_hrep_numpy,
    "tiled": ray_scale_tiled,
    "fused-numpy": lambda N, b, d, **kw: ray_scale_fused(N, b, d, backend="numpy", **kw),
}


# ------------------------------------------------------------ AttainableMomentSet.contains
def test_contains_tolerance_is_in_moment_units_and_the_boundary_is_inside():
    """B = I, |u| <= 1: the cube [-1, 1]³ (size 3).  (1, 0, 0) is on a facet (violation exactly 0): inside with
    tol = 0.  (1.5, 0, 0) violates by 0.5: inside with tol = 0.6, outside with tol = 0.4.  The default tol is
    1e-9 x size = 3e-9: 2e-9 outside is inside, 4e-9 outside is not."""
    cube = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    assert cube.contains([1.0, 0.0, 0.0], tol=0.0)[0]
    assert cube.contains([0.2, 0.0, 0.0], tol=0.0)[0]
    assert cube.contains([1.5, 0.0, 0.0], tol=0.6)[0]
    assert not cube.contains([1.5, 0.0, 0.0], tol=0.4)[0]
    assert cube.contains([1 + 2e-9, 0.0, 0.0])[0]
    assert not cube.contains([1 + 4e-9, 0.0, 0.0])[0]


def test_contains_rejects_a_bad_tolerance_by_name():
    cube = AttainableMomentSet(np.eye(3), -np.ones(3), np.ones(3))
    with pytest.raises(InputError, match=r"^tol must be non-negative; got -1.0$"):
        cube.contains([0.0, 0.0, 0.0], tol=-1.0)
    with pytest.raises(InputError, match=r"\btol\b.*finite"):
        cube.contains([0.0, 0.0, 0.0], tol=float("nan"))
    with pytest.raises(InputError, match=r"^tol must be a scalar"):
        cube.contains([0.0, 0.0, 0.0], tol=[1.0, 2.0])


# ------------------------------------------------------------------------------- hull
def test_box_corners_are_all_two_to_the_m_corners():
    """u in [0, 1] x [0, 2] x [-1, 1]: 8 distinct corners, each coordinate at one of its two limits."""
    corners = box_corners(np.array([0.0, 0.0, -1.0]), np.array([1.0, 2.0, 1.0]))
    assert corners.shape == (8, 3)
    want = {(a, b, c) for a in (0.0, 1.0) for b in (0.0, 2.0) for c in (-1.0, 1.0)}
    assert {tuple(row) for row in corners} == want


# ------------------------------------------------------------------------------ volume
def test_volume_of_fewer_generators_than_dimensions_is_zero():
    assert zonotope_volume(np.ones((3, 2))) == 0.0


def test_volume_sums_every_block_of_subsets():
    """70 unit generators along the axes (24 along x, 23 along y, 23 along z) make the box of sides 48, 46, 46:
    volume 101,568.  There are C(70, 3) = 54,740 subsets, more than one block of 50,000."""
    G = np.zeros((3, 70))
    G[0, :24] = 1.0
    G[1, 24:47] = 1.0
    G[2, 47:] = 1.0
    assert zonotope_volume(G) == pytest.approx(48.0 * 46.0 * 46.0, rel=1e-12)


# ------------------------------------------------------------- ray solvers: shared rules
@pytest.mark.parametrize("name", sorted(RAY_FUNCTIONS))
def test_zero_offset_facet_tolerance_scales_with_the_direction_length(name):
    """Facet 0 (x <= 0) holds the start point.  A direction leaves it when n.d > facing_tol |d|.
    d = (0.05, 100), facing_tol = 1e-3: 0.05 < 0.1, so the ray is not stopped there and reaches y = 1 at
    λ = 0.01; d = (0.2, 100): 0.2 > 0.1 leaves, λ = 0 on facet 0."""
    N, b = SQUARE
    fn = RAY_FUNCTIONS[name]
    scale, facet = fn(N, b, np.array([[0.05, 100.0], [0.2, 100.0]]), facing_tol=1e-3)
    assert scale[0] == pytest.approx(0.01, rel=1e-15) and facet[0] == 1
    assert scale[1] == 0.0 and facet[1] == 0


@pytest.mark.parametrize("name", sorted(RAY_FUNCTIONS))
def test_a_tangent_direction_with_zero_tolerance_does_not_leave(name):
    """facing_tol = 0 is allowed; d = (0, 1) is tangent to facet 0 (n.d = 0, not > 0): λ = 1 on facet 1."""
    N, b = SQUARE
    scale, facet = RAY_FUNCTIONS[name](N, b, np.array([[0.0, 1.0], [0.0, 2.0]]), facing_tol=0.0)
    assert_allclose(scale, [1.0, 0.5], rtol=1e-15)
    assert np.array_equal(facet, [1, 1])


@pytest.mark.parametrize("name", sorted(RAY_FUNCTIONS))
def test_a_direction_no_facet_faces_is_unbounded_quietly(name):
    """Half-planes x <= 1, y <= 1: d = (-1, 0) scores (-1, 0), whose maximum is exactly 0 — no facet faces it:
    λ = inf, facet -1, and no divide-by-zero warning.  Facet indices are integers (intp)."""
    N = np.array([[1.0, 0.0], [0.0, 1.0]])
    b = np.array([1.0, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scale, facet = RAY_FUNCTIONS[name](N, b, np.array([[-1.0, 0.0], [2.0, 0.0]]))
    assert scale[0] == np.inf and facet[0] == -1
    assert scale[1] == 0.5 and facet[1] == 0
    assert facet.dtype == np.intp


def test_only_zero_offset_facets_over_more_than_one_chunk():
    """All offsets 0 (the start point is a vertex of the cone x <= 0, y <= 0): 70,000 directions, more than
    one chunk of the numpy reference; those leaving the cone get λ = 0, the others inf."""
    N = np.array([[1.0, 0.0], [0.0, 1.0]])
    b = np.zeros(2)
    d = np.tile([[1.0, -1.0], [-1.0, -1.0]], (35_000, 1))
    scale, facet = ray_scale_hrep_numpy(N, b, d)
    assert np.all(scale[0::2] == 0.0) and np.all(facet[0::2] == 0)
    assert np.all(scale[1::2] == np.inf) and np.all(facet[1::2] == -1)


def test_tiled_ties_keep_the_earlier_facet_across_tiles():
    """Facets 0 and 3 are the same half-plane x <= 2; with 16 directions and 16-element tiles every facet is in
    its own tile, and the tie must still go to facet 0 (the first, as np.argmax)."""
    N = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [1.0, 0.0]])
    b = np.array([2.0, 1.0, 1.0, 2.0])
    d = np.tile([[1.0, 0.0]], (16, 1))
    scale, facet = ray_scale_tiled(N, b, d, tile_elements=16)
    assert_allclose(scale, 2.0, rtol=1e-15)
    assert np.all(facet == 0)


def test_tiled_over_many_tiles_matches_the_brute_force_minimum():
    """Random polytope (60 facets, offsets in [0.5, 1.5]), 200 directions, tiles of 64 scores:
    λ = min over n.d > 0 of b / (n.d), and its arg-min, computed directly."""
    rng = np.random.default_rng(11)
    N = rng.standard_normal((60, 3))
    b = rng.uniform(0.5, 1.5, 60)
    d = rng.standard_normal((200, 3))
    dots = d @ N.T
    with np.errstate(divide="ignore"):
        ratio = np.where(dots > 0, b / dots, np.inf)
    scale, facet = ray_scale_tiled(N, b, d, tile_elements=64)
    assert_allclose(scale, ratio.min(axis=1), rtol=1e-13)
    assert np.array_equal(facet, ratio.argmin(axis=1))


# ------------------------------------------------------------------ input checks, by name
def test_kernel_input_errors_name_the_argument_and_the_expected_shape():
    N, b = SQUARE
    d = np.array([[1.0, 0.0]])
    with pytest.raises(ShapeError, match=r"^normals must have shape \(F, r\); got shape \(4,\)$"):
        ray_scale_tiled(N[:, 0], b, d)
    with pytest.raises(ShapeError, match=r"^offsets must have shape \(F,\); got shape \(4, 1\)$"):
        ray_scale_tiled(N, b[:, None], d)
    with pytest.raises(ShapeError, match=r"^offsets has length 3; expected 4 \(one per row of normals\)$"):
        ray_scale_tiled(N, b[:3], d)
    with pytest.raises(InputError, match=r"^normals must hold real numbers"):
        ray_scale_tiled(N.astype(complex), b, d)
    with pytest.raises(InputError, match=r"^facing_tol must be a real number; got str$"):
        ray_scale_tiled(N, b, d, facing_tol="1e-13")
    with pytest.raises(InputError, match=r"^facing_tol must be finite and non-negative; got -1.0$"):
        ray_scale_tiled(N, b, d, facing_tol=-1.0)
    for bad in (0, True, 2.5):
        with pytest.raises(InputError, match=r"^tile_elements must be a positive integer; got"):
            ray_scale_tiled(N, b, d, tile_elements=bad)
    with pytest.raises(InputError, match=r"^backend must be one of auto, numba, numpy; got 'fast'$"):
        ray_scale_fused(N, b, d, backend="fast")


def test_an_empty_environment_variable_means_auto(monkeypatch):
    monkeypatch.setenv(kernels.ENV_VAR, "")
    assert kernel_backend() == ("numba" if kernels.numba_available() else "numpy")
    monkeypatch.setenv(kernels.ENV_VAR, "  NumPy ")
    assert kernel_backend() == "numpy"


@pytest.mark.parametrize("env", ["numpy", "numba"], ids=["reference-kernel", "compiled-kernel"])
def test_ray_scale_hrep_passes_the_tolerance_to_either_backend(monkeypatch, env):
    """The same answers as the numpy reference with a non-default facing_tol, whichever backend runs."""
    if env == "numba" and not kernels.numba_available():
        pytest.skip("numba is not installed")
    monkeypatch.setenv(kernels.ENV_VAR, env)
    N, b = SQUARE
    d = np.array([[0.05, 100.0], [0.2, 100.0], [-1.0, 0.5]])
    scale, facet = ray_scale_hrep(N, b, d, facing_tol=1e-3)
    assert_allclose(scale, [0.01, 0.0, 1.0], rtol=1e-15)
    assert np.array_equal(facet, [1, 0, 2])
