"""Tests of the fused ray kernels (``alloc.geometry.kernels``) against ``ray_scale_hrep_numpy``.

Agreement policy.  Both the numba kernel and ``ray_scale_hrep_numpy`` compute each
score as ``(n / b) . d``; the kernel's dot product is the in-order FMA chain
that OpenBLAS's dgemm computes, so wherever the reference's products go
through gemm (every chunk of at least two directions, at least two facets of
each kind used) the results are compared **bit for bit** (``_exact_case``),
provided this machine's BLAS is such a gemm (``GEMM_IS_FMA_CHAIN``, probed
below; otherwise those tests skip).  Elsewhere (numpy's gemv for a chunk of
one direction or a single facet, whose summation order differs) each score
may differ by a few units in the last place of ``sum_k |d_k w_k|``; there
``_assert_within_rounding`` checks λ and the facet against a bound of
``4 r eps sum_k |d_k w_k|`` on the scores, computed in extended precision.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_message
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from alloc.errors import DependencyUnavailableError, InputError, NonFiniteError, ShapeError
from alloc.geometry import AttainableMomentSet, kernels, uniform_directions
from alloc.geometry.kernels import kernel_backend, ray_scale_fused, ray_scale_tiled
from alloc.geometry.zonotope import CHUNK_ELEMENTS, ray_scale_hrep, ray_scale_hrep_numpy

EPS = np.finfo(float).eps
ROOT = Path(__file__).resolve().parents[2]


def _fma_exact(a: float, b: float, c: float) -> float:
    """``a * b + c`` rounded once (exact rational arithmetic, then one rounding to float)."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _gemm_is_fma_chain() -> bool:
    """Whether numpy's matrix-matrix product here is the in-order FMA chain, element by element."""
    rng = np.random.default_rng(0)
    for r in (2, 3, 5):
        A = rng.standard_normal((6, r))
        B = rng.standard_normal((r, 5))
        C = np.asfortranarray(A) @ B
        for i in range(A.shape[0]):
            for j in range(B.shape[1]):
                s = A[i, 0] * B[0, j]
                for k in range(1, r):
                    s = _fma_exact(A[i, k], B[k, j], s)
                if s != C[i, j]:
                    return False
    return True


GEMM_IS_FMA_CHAIN = _gemm_is_fma_chain()
needs_fma_gemm = pytest.mark.skipif(
    not GEMM_IS_FMA_CHAIN, reason="this BLAS's dgemm is not the in-order FMA chain: bit-for-bit agreement not expected"
)
BACKENDS = [pytest.param("numba", id="numba"), pytest.param("numpy", id="numpy-tiled")]


def _fused(backend: str, *, tile: int | None = None):
    """``ray_scale_fused`` on one backend (``tile``: ``ray_scale_tiled`` with that tile size)."""
    if backend == "numba" and not kernels.numba_available():
        pytest.skip("numba is not installed")
    if tile is not None:
        return lambda N, b, d, **kw: ray_scale_tiled(N, b, d, tile_elements=tile, **kw)
    return lambda N, b, d, **kw: ray_scale_fused(N, b, d, backend=backend, **kw)


def _exact_case(offsets: np.ndarray, n: int, r: int) -> bool:
    """Whether every product ``ray_scale_hrep_numpy`` forms for these inputs is a gemm (or a single product).

    Positive facets: chunks of ``CHUNK_ELEMENTS // F+`` directions, none of
    one direction, and F+ >= 2; zero-offset facets: one product over all
    directions, n >= 2 and F0 >= 2.  With r = 1 every path is one product.
    """
    if r <= 1:
        return True
    n_pos = int(np.count_nonzero(offsets > 0))
    n_zero = int(np.count_nonzero(offsets <= 0))
    if n_pos:
        step = max(1, CHUNK_ELEMENTS // n_pos)
        if n_pos < 2 or step < 2 or n % step == 1 or (n < 2):
            return False
    return not (n_zero and (n_zero < 2 or n < 2))


def _tiled_exact_case(offsets: np.ndarray, n: int, r: int, tile: int) -> bool:
    """Whether every product ``ray_scale_tiled`` forms is a gemm: no block of one direction or one facet."""
    if r <= 1:
        return True
    n_pos = int(np.count_nonzero(offsets > 0))
    n_zero = int(np.count_nonzero(offsets <= 0))
    rows = min(n, max(kernels.MIN_TILE_DIRECTIONS, tile // max(n_pos, 1)))
    if n < 2 or rows < 2 or n % rows == 1:
        return n_pos == 0 and n_zero == 0
    if n_pos:
        cols = min(n_pos, max(1, tile // rows))
        if cols < 2 or n_pos % cols == 1:
            return False
    if n_zero:
        step = max(1, tile // n_zero)
        if n_zero < 2 or step < 2 or any(size % step == 1 for size in {rows, n % rows or rows}):
            return False
    return True


def _assert_within_rounding(
    N: np.ndarray,
    b: np.ndarray,
    d: np.ndarray,
    got: tuple[np.ndarray, np.ndarray],
    ref: tuple[np.ndarray, np.ndarray],
    *,
    tol: float = 1e-13,
) -> None:
    """λ and facet agree with the reference up to the rounding of the scores (see the module docstring)."""
    scale, facet = got
    ref_scale, _ = ref
    r = N.shape[1]
    pos = np.flatnonzero(b > 0)
    zero = np.flatnonzero(b <= 0)
    W = (N[pos] / b[pos, None]).astype(np.longdouble)
    dl = d.astype(np.longdouble)
    score = dl @ W.T  # (n, F+), extended precision
    slack = 4 * max(r, 1) * EPS * (np.abs(d) @ np.abs(N[pos] / b[pos, None]).T) + 1e-300  # (n, F+)
    for i in range(d.shape[0]):
        # zero-offset facets: λ = 0 unless the decision sits within rounding of the threshold
        dots = dl[i] @ N[zero].T.astype(np.longdouble) if zero.size else np.zeros(0)
        thr = tol * np.linalg.norm(d[i])
        dslack = 4 * max(r, 1) * EPS * (np.abs(d[i]) @ np.abs(N[zero]).T) if zero.size else np.zeros(0)
        sure_leave = dots > thr + dslack
        unsure = np.abs(dots - thr) <= dslack
        if ref_scale[i] == 0.0 and scale[i] == 0.0:
            continue
        if np.any(unsure):
            continue  # a threshold tie to rounding: either answer is right
        assert not np.any(sure_leave), f"row {i}: leaves a zero-offset facet, λ must be 0"
        if pos.size == 0:
            assert scale[i] == np.inf and facet[i] == -1
            continue
        top = np.max(score[i])
        if top <= slack[i, np.argmax(score[i])]:
            continue  # no facet faces d beyond rounding: inf or a huge λ are both right
        assert np.isfinite(scale[i]) and facet[i] >= 0, f"row {i}: expected a finite λ"
        k = int(np.searchsorted(pos, facet[i]))
        assert pos[k] == facet[i], f"row {i}: facet {facet[i]} is not a positive-offset facet"
        assert score[i, k] >= top - 2 * slack[i].max(), f"row {i}: facet {facet[i]} does not attain the maximum"
        np.testing.assert_allclose(
            1.0 / scale[i], 1.0 / ref_scale[i], rtol=0, atol=float(4 * slack[i].max()), err_msg=f"row {i}"
        )


def _check(backend: str, N, b, d, *, tile: int | None = None, **kw) -> tuple[np.ndarray, np.ndarray]:
    """Run a backend and the reference: bit for bit where both form only gemm products, else within rounding."""
    got = _fused(backend, tile=tile)(N, b, d, **kw)
    ref = ray_scale_hrep_numpy(N, b, d, **kw)
    assert got[0].shape == (d.shape[0],) and got[1].shape == (d.shape[0],)
    assert got[0].dtype == np.float64 and got[1].dtype == np.intp
    n, r = d.shape[0], N.shape[1]
    exact = GEMM_IS_FMA_CHAIN and _exact_case(b, n, r)
    if backend == "numpy":
        exact = exact and _tiled_exact_case(b, n, r, kernels.TILE_ELEMENTS if tile is None else tile)
    if exact:
        np.testing.assert_array_equal(got[0], ref[0], err_msg=f"{backend}: λ, bit for bit")
        np.testing.assert_array_equal(got[1], ref[1], err_msg=f"{backend}: facet")
    else:
        _assert_within_rounding(N, b, d, got, ref, tol=kw.get("facing_tol", 1e-13))
    return got


def _random_set(k: int, m: int, seed: int, *, boundary: bool = False) -> AttainableMomentSet:
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((k, m))
    u_min = -rng.random(m) - 0.05
    u_max = rng.random(m) + 0.1
    if boundary:  # origin at a vertex: the support point of a random direction (on >= k facets)
        u_o = np.where(B.T @ rng.standard_normal(k) > 0, u_max, u_min)
    else:
        u_o = u_min + (u_max - u_min) * rng.uniform(0.2, 0.8, m)
    return AttainableMomentSet(B, u_min, u_max, origin=B @ u_o)


# ------------------------------------------------------------------------- known answers
@pytest.mark.parametrize("backend", BACKENDS)
def test_cube_known_answers(backend: str) -> None:
    """Cube [-1, 1]^3 from its centre: λ along (1,1,1)/√3 is √3, along e_i is 1; first facet on ties."""
    fused = _fused(backend)
    N = np.vstack([np.eye(3), -np.eye(3)])
    b = np.ones(6)
    d = np.array([[1, 1, 1], [0, 0, 2], [-1, 0, 0], [1, 1, 0]]) / np.array([[np.sqrt(3)], [1], [1], [1]])
    scale, facet = fused(N, b, d)
    np.testing.assert_allclose(scale, [np.sqrt(3), 0.5, 1.0, 1.0], rtol=1e-15)
    np.testing.assert_array_equal(facet, [0, 2, 3, 0])  # ties: the first facet of the maximum


@pytest.mark.parametrize("backend", BACKENDS)
def test_origin_on_a_face(backend: str) -> None:
    """Cube [0, 2]^3 seen from (1, 1, 0), on the face z = 0: λ = 0 leaving it, λ = 1 along ±x."""
    N = np.vstack([np.eye(3), -np.eye(3)])
    b = np.array([1.0, 1.0, 2.0, 1.0, 1.0, 0.0])  # -z <= 0 is the face the origin sits on
    d = np.array([[0, 0, -1.0], [1.0, 0, 0], [-1.0, 0, 0], [0, 0, 1.0], [1.0, 0, -1e-14], [1.0, 0, -1e-12]])
    scale, facet = _check(backend, N, b, d)
    np.testing.assert_array_equal(scale, [0.0, 1.0, 1.0, 2.0, 1.0, 0.0])
    np.testing.assert_array_equal(facet, [5, 0, 3, 2, 0, 5])  # -1e-14 is within facing_tol of the face


@pytest.mark.parametrize("backend", BACKENDS)
def test_no_facing_facet_and_half_spaces(backend: str) -> None:
    """One half-space x <= 2: λ = 2/d_x facing it, inf and -1 away from it (and along it)."""
    N = np.array([[1.0, 0.0]])
    b = np.array([2.0])
    d = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [4.0, 3.0]])
    scale, facet = _check(backend, N, b, d)
    np.testing.assert_array_equal(scale, [2.0, np.inf, np.inf, 0.5])
    np.testing.assert_array_equal(facet, [0, -1, -1, 0])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("r", [1, 2, 3, 6])
def test_empty_inputs(backend: str, r: int) -> None:
    """No facets: every λ is inf (facet -1); no directions: empty results."""
    fused = _fused(backend)
    d = np.ones((5, r))
    scale, facet = fused(np.zeros((0, r)), np.zeros(0), d)
    np.testing.assert_array_equal(scale, np.full(5, np.inf))
    np.testing.assert_array_equal(facet, np.full(5, -1))
    scale, facet = fused(np.ones((4, r)), np.ones(4), np.zeros((0, r)))
    assert scale.shape == (0,) and facet.shape == (0,) and facet.dtype == np.intp


@pytest.mark.parametrize("backend", BACKENDS)
def test_only_zero_offset_facets(backend: str) -> None:
    """A cone (all offsets 0): λ = 0 leaving it, inf inside it, as ray_scale_hrep_numpy."""
    N = np.array([[1.0, 0.0], [0.0, 1.0]])
    b = np.zeros(2)
    d = np.array([[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]])
    scale, facet = _check(backend, N, b, d)
    np.testing.assert_array_equal(scale, [np.inf, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(facet, [-1, 0, 1, 0])


# ----------------------------------------------------------------- random sets, bit for bit
@needs_fma_gemm
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("k", "m"), [(2, 5), (2, 9), (3, 8), (3, 16), (4, 9), (4, 16), (5, 9), (6, 10), (7, 9)])
@pytest.mark.parametrize("boundary", [False, True], ids=["interior", "boundary"])
def test_random_sets_bit_for_bit(backend: str, k: int, m: int, boundary: bool) -> None:
    """λ and facet identical to ray_scale_hrep_numpy (AMS facets, interior and boundary origins, r = 2...7)."""
    ams = _random_set(k, m, seed=100 * k + m, boundary=boundary)
    N, b = ams.normals, ams.offsets
    if boundary:
        assert np.count_nonzero(b == 0) >= 2, "the boundary case must have zero-offset facets"
    for n in (2, 255, 256, 257, 3001):
        d = uniform_directions(n, k, seed=n)
        assert _exact_case(b, n, k)
        _check(backend, N, b, d)


@needs_fma_gemm
@pytest.mark.parametrize("backend", BACKENDS)
def test_duplicate_facets_tie_to_the_first(backend: str) -> None:
    """Facets repeated (exact ties) and permuted: the first row of the maximum wins, as np.argmax."""
    fused = _fused(backend)
    ams = _random_set(3, 7, seed=5)
    N, b = ams.normals, ams.offsets
    rng = np.random.default_rng(1)
    rows = rng.permutation(np.concatenate([np.arange(N.shape[0])] * 3))
    d = uniform_directions(500, 3, seed=2)
    scale, facet = _check(backend, N[rows], b[rows], d)
    first = {}
    for i, row in enumerate(rows):
        first.setdefault(int(row), i)
    base_scale, base_facet = fused(N, b, d)
    np.testing.assert_array_equal(scale, base_scale)
    np.testing.assert_array_equal(facet, [first[int(f)] for f in base_facet])


def test_single_direction_and_single_facet_within_rounding() -> None:
    """Where numpy's product is a gemv (n = 1, F+ = 1), agreement to the rounding of the scores."""
    ams = _random_set(4, 9, seed=3)
    d = uniform_directions(40, 4, seed=4)
    for backend in ("numba", "numpy"):
        for i in range(d.shape[0]):
            _check(backend, ams.normals, ams.offsets, d[i : i + 1])
        _check(backend, ams.normals[:1], np.ones(1), d)


def test_large_facet_count() -> None:
    """k = 6, m = 14 (4,004 facets): numba and tiled (facet blocks) against ray_scale_hrep_numpy."""
    ams = _random_set(6, 14, seed=11)
    d = uniform_directions(300, 6, seed=12)
    for backend in ("numba", "numpy"):
        _check(backend, ams.normals, ams.offsets, d)


@pytest.mark.parametrize("tile", [1, 7, 64, 320, 4096])
def test_tiled_any_tile_size(tile: int) -> None:
    """Many direction and facet blocks (small tiles): the running arg-max across blocks is np.argmax's."""
    ams = _random_set(4, 10, seed=21, boundary=True)
    d = uniform_directions(700, 4, seed=22)
    assert np.count_nonzero(ams.offsets == 0) >= 2
    # tile 1 and 7: blocks of one facet (gemv, within rounding); 320, 4096: gemm blocks, bit for bit
    _check("numpy", ams.normals, ams.offsets, d, tile=tile)


# -------------------------------------------------------------------------- input handling
@pytest.mark.parametrize("backend", BACKENDS)
def test_non_contiguous_and_fortran_inputs(backend: str) -> None:
    """Fortran-ordered, strided and transposed-view inputs give the same answer as C-ordered copies."""
    fused = _fused(backend)
    ams = _random_set(3, 8, seed=8, boundary=True)
    N, b = ams.normals, ams.offsets
    d = uniform_directions(2000, 3, seed=9)
    want = fused(N, b, d[::2].copy())
    for NN, bb, dd in (
        (np.asfortranarray(N), b, np.asfortranarray(d[::2])),
        (N, np.repeat(b, 2)[::2], d[::2]),
        (np.ascontiguousarray(N.T).T, b, np.ascontiguousarray(d[::2].T).T),
    ):
        got = fused(NN, bb, dd)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


@pytest.mark.parametrize("backend", BACKENDS)
def test_float32_and_integer_input_converted(backend: str) -> None:
    """float32 and integer arrays are converted to float64 exactly: the same as ray_scale_hrep_numpy on them."""
    fused = _fused(backend)
    ams = _random_set(3, 6, seed=4)
    N, b = ams.normals, ams.offsets
    d32 = uniform_directions(300, 3, seed=5).astype(np.float32)
    got = fused(N.astype(np.float32), b.astype(np.float32), d32)
    ref = fused(N.astype(np.float32).astype(float), b.astype(np.float32).astype(float), d32.astype(float))
    np.testing.assert_array_equal(got[0], ref[0])
    np.testing.assert_array_equal(got[1], ref[1])
    assert got[0].dtype == np.float64
    if GEMM_IS_FMA_CHAIN:  # numpy promotes the float32 operand the same way
        np.testing.assert_array_equal(
            got[0], ray_scale_hrep_numpy(N.astype(np.float32).astype(float), b.astype(np.float32).astype(float), d32)[0]
        )
    scale, facet = fused(np.array([[1, 0], [0, 1]]), np.array([2, 4]), np.array([[1, 1], [3, 0]]))
    np.testing.assert_array_equal(scale, [2.0, 2.0 / 3.0])
    np.testing.assert_array_equal(facet, [0, 0])


@pytest.mark.parametrize("backend", BACKENDS)
def test_invalid_input_messages(backend: str) -> None:
    """Shapes, dtypes, non-finite values and options are rejected with messages naming the argument."""
    fused = _fused(backend)
    N, b, d = np.eye(3), np.ones(3), np.ones((4, 3))
    with pytest.raises(ShapeError, match="directions has 2 columns; expected 3"):
        fused(N, b, np.ones((4, 2)))
    with pytest.raises(ShapeError, match="offsets has length 2; expected 3"):
        fused(N, np.ones(2), d)
    with pytest.raises(ShapeError, match=r"directions must have shape \(n, r\); got shape \(3,\)"):
        fused(N, b, np.ones(3))
    with pytest.raises(InputError, match="dtype complex128"):
        fused(N, b, d.astype(complex))
    bad = d.copy()
    bad[2, 1] = np.nan
    with pytest.raises(NonFiniteError, match=r"directions must be finite; found nan at index \(2, 1\)"):
        fused(N, b, bad)
    with pytest.raises(NonFiniteError, match=r"offsets must be finite; found inf at index \(1\)"):
        fused(N, np.array([1.0, np.inf, 1.0]), d)
    badN = N.copy()
    badN[0, 2] = -np.inf
    with pytest.raises(NonFiniteError, match="normals must be finite"):
        fused(badN, b, d)
    with pytest.raises(InputError, match="facing_tol must be finite and non-negative; got -1"):
        fused(N, b, d, facing_tol=-1.0)


def test_nonfinite_direction_in_a_later_block() -> None:
    """The numba kernel's in-loop check also finds a NaN far into the batch."""
    fused = _fused("numba")
    d = np.ones((5000, 3))
    d[4321, 0] = np.inf
    with pytest.raises(NonFiniteError, match=r"index \(4321, 0\)"):
        fused(np.eye(3), np.ones(3), d)


# ----------------------------------------------------------------------------- backends
def test_backend_selection(monkeypatch: pytest.MonkeyPatch) -> None:
    """Argument over environment variable over auto; unknown names and a missing numba are errors."""
    monkeypatch.delenv(kernels.ENV_VAR, raising=False)
    assert kernel_backend("numpy") == "numpy"
    assert kernel_backend() == ("numba" if kernels.numba_available() else "numpy")
    monkeypatch.setenv(kernels.ENV_VAR, "numpy")
    assert kernel_backend() == "numpy"
    with pytest.raises(InputError, match="backend must be one of auto, numba, numpy; got 'fast'"):
        kernel_backend("fast")
    monkeypatch.setenv(kernels.ENV_VAR, "gpu")
    with pytest.raises(InputError, match="environment variable ALLOC_RAY_KERNEL must be one of"):
        kernel_backend()
    monkeypatch.setenv(kernels.ENV_VAR, "auto")
    monkeypatch.setattr(kernels, "_numba_module", lambda: None)
    assert kernel_backend() == "numpy"
    with pytest.raises(DependencyUnavailableError, match="pip install numba"):
        kernel_backend("numba")
    scale, _ = ray_scale_fused(np.eye(2), np.ones(2), np.array([[1.0, 0.5]]))  # falls back to numpy
    np.testing.assert_array_equal(scale, [1.0])


def test_environment_forces_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """ALLOC_RAY_KERNEL=numpy makes ray_scale_fused run the tiled numpy kernel."""
    calls = []
    real = kernels._tiled
    monkeypatch.setattr(kernels, "_tiled", lambda *a: calls.append(1) or real(*a))
    monkeypatch.setenv(kernels.ENV_VAR, "numpy")
    ray_scale_fused(np.eye(2), np.ones(2), np.ones((3, 2)))
    assert calls == [1]


def test_import_is_lazy() -> None:
    """``import alloc`` and ``import alloc.geometry.kernels`` import no numba; the first call does."""
    code = (
        "import sys, alloc, alloc.geometry.kernels as k; a = 'numba' in sys.modules; "
        "k.ray_scale_fused([[1.0]], [1.0], [[2.0]]); print(a, 'numba' in sys.modules)"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop(kernels.ENV_VAR, None)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True, timeout=300)
    assert out.stdout.split() == ["False", str(kernels.numba_available())]


# ------------------------------------------------- rules shared by the numpy reference, tiled and fused kernels
SQUARE = (np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]), np.array([0.0, 1.0, 1.0, 1.0]))
"""The square [-1, 1]² seen from (1, 0)'s neighbour: facet 0 (x <= 0) passes through the start point."""


RAY_FUNCTIONS = {
    "hrep-numpy": ray_scale_hrep_numpy,
    "tiled": ray_scale_tiled,
    "fused-numpy": lambda N, b, d, **kw: ray_scale_fused(N, b, d, backend="numpy", **kw),
}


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


def test_kernel_input_errors_name_the_argument_and_the_expected_shape():
    N, b = SQUARE
    d = np.array([[1.0, 0.0]])
    with pytest.raises(ShapeError) as info:
        ray_scale_tiled(N[:, 0], b, d)
    assert_message(info, "normals", "(F, r)", "(4,)")
    with pytest.raises(ShapeError) as info:
        ray_scale_tiled(N, b[:, None], d)
    assert_message(info, "offsets", "(F,)", "(4, 1)")
    with pytest.raises(ShapeError) as info:
        ray_scale_tiled(N, b[:3], d)
    assert_message(info, "offsets", "length 3", "4", "normals")
    with pytest.raises(InputError) as info:
        ray_scale_tiled(N.astype(complex), b, d)
    assert_message(info, "normals", "real numbers")
    with pytest.raises(InputError) as info:
        ray_scale_tiled(N, b, d, facing_tol="1e-13")
    assert_message(info, "facing_tol", "real number", "str")
    with pytest.raises(InputError) as info:
        ray_scale_tiled(N, b, d, facing_tol=-1.0)
    assert_message(info, "facing_tol", "finite and non-negative", "-1.0")
    for bad in (0, True, 2.5):
        with pytest.raises(InputError) as info:
            ray_scale_tiled(N, b, d, tile_elements=bad)
        assert_message(info, "tile_elements", "positive integer", repr(bad))
    with pytest.raises(InputError) as info:
        ray_scale_fused(N, b, d, backend="fast")
    assert_message(info, "backend", "auto, numba, numpy", "'fast'")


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


# ----------------------------------------------------------------------------- properties
@st.composite
def hrep_problems(draw):
    """Random H-representations: duplicates, zero and negative offsets, directions facing nothing."""
    r = draw(st.integers(1, 7))
    F = draw(st.integers(0, 40))
    n = draw(st.integers(1, 40))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    N = rng.standard_normal((F, r))
    b = rng.uniform(0.1, 3.0, F)
    kind = rng.integers(0, 6, F)
    b[kind == 0] = 0.0  # origin on that facet
    b[kind == 1] = -rng.uniform(0, 1, np.count_nonzero(kind == 1)) * draw(st.sampled_from([0.0, 1.0]))
    if F >= 2 and draw(st.booleans()):  # exact duplicates: ties
        dup = rng.integers(0, F, F // 2)
        N[F - dup.size :] = N[dup]
        b[F - dup.size :] = b[dup]
    d = rng.standard_normal((n, r)) * draw(st.sampled_from([1e-3, 1.0, 1e3]))
    if F and draw(st.booleans()):  # a direction that faces no facet: -sum of normals for a cone
        d[0] = -N.sum(axis=0) if np.any(N.sum(axis=0)) else d[0]
    return N, b, d


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(problem=hrep_problems())
def test_property_matches_reference(problem) -> None:
    """For any H-representation (any r, F, ties, zero or negative offsets), both backends give
    ray_scale_hrep_numpy's λ and facet: bit for bit where its products are gemm, else to the rounding of the scores."""
    N, b, d = problem
    for backend in ("numba", "numpy"):
        if backend == "numba" and not kernels.numba_available():
            continue
        _check(backend, N, b, d)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(k=st.integers(2, 5), extra=st.integers(0, 5), seed=st.integers(0, 10_000), boundary=st.booleans())
def test_property_boundary_point(k: int, extra: int, seed: int, boundary: bool) -> None:
    """λ d lies in the set and on the reported facet: ``n_f . (λ d) = b_f`` and ``N (λ d) <= b`` to 1e-12."""
    ams = _random_set(k, k + extra, seed, boundary=boundary)
    d = uniform_directions(64, k, seed=seed)
    scale, facet = ray_scale_fused(ams.normals, ams.offsets, d)
    assert np.all(np.isfinite(scale)) and np.all(facet >= 0)
    x = scale[:, None] * d
    size = ams.size
    np.testing.assert_allclose(
        np.einsum("ij,ij->i", ams.normals[facet], x), ams.offsets[facet], rtol=0, atol=1e-12 * size
    )
    assert np.all(x @ ams.normals.T <= ams.offsets + 1e-12 * size)
