"""``"sls"`` and ``"mls"`` (QCAT's sls_alloc and mls_alloc) against an independent two-stage formulation.

The reference solves the sequential problem stage by stage with other solvers:
stage 1, ``min ||W_v (B u - v)||`` on the box, by scipy's bounded-variable
least squares (BVLS), which gives the unique best moment ``y* = W_v B u_1``;
stage 2, ``min ||W_u (u - u_d)||^2`` subject to ``W_v B u = y*`` and the box,
by Clarabel's interior-point QP (tolerances 1e-12).  The answer of the
sequential problem is unique (``W_u`` non-singular), so the allocators'
commands must equal the reference's.  Tolerance: Clarabel's 1e-12 gaps give u
to ~1e-8 of a range on these well-scaled sets (checked against the KKT
conditions the allocators' own check reads), so ``u`` is compared within
``2e-7`` of the effectors' largest range, and the moment error within
``1e-9`` of the set's size.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose
from qp_reference import best_moment, box_qp

from alloc import AttainableMomentSet
from alloc.allocation import allocate
from alloc.errors import InputError
from alloc.runtime.data import builtin_sets
from alloc.runtime.files import load_set

pytest.importorskip("clarabel")

U_RTOL = 2e-7


def reference(ams: AttainableMomentSet, d: np.ndarray, Wu: np.ndarray, Wv: np.ndarray, ud: np.ndarray) -> np.ndarray:
    A = Wv @ ams.B
    H = Wu.T @ Wu
    out = []
    for row in d:
        y = best_moment(A, Wv @ (ams.origin + row), ams.u_min, ams.u_max)
        out.append(box_qp(2.0 * H, -2.0 * H @ ud, A, y, ams.u_min, ams.u_max))
    return np.array(out)


def random_case(seed: int, k: int, m: int):
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((k, m))
    lo = -rng.uniform(0.1, 2.0, m)
    hi = rng.uniform(0.1, 2.0, m)
    ams = AttainableMomentSet(B, lo, hi)
    inside = rng.uniform(-1.0, 1.0, (40, m)) * 0.5 * (hi - lo) + 0.5 * (hi + lo)
    d = np.vstack([inside @ B.T, rng.standard_normal((40, k)) * 1.5 * ams.size])  # attainable, then mostly not
    return ams, d, rng


def check_against_reference(ams, d, method, options, Wu, Wv, ud, label):
    res = allocate(ams, d, method=method, options=options)
    ref = reference(ams, d, Wu, Wv, ud)
    span = float(np.max(ams.u_max - ams.u_min))
    assert set(res.status.tolist()) <= {"met", "unmet"}, (label, sorted(set(res.status.tolist())))
    assert np.all(res.u >= ams.u_min) and np.all(res.u <= ams.u_max)
    assert_allclose(res.u, ref, rtol=0, atol=U_RTOL * span, err_msg=f"{label} {method}")
    err_ref = np.linalg.norm(Wv @ (ref @ ams.B.T - ams.origin - d).T, axis=0)
    err = np.linalg.norm(Wv @ (res.u @ ams.B.T - ams.origin - d).T, axis=0)
    assert_allclose(err, err_ref, rtol=0, atol=1e-9 * ams.size, err_msg=f"{label} {method}")
    return res


@pytest.mark.parametrize("method", ["sls", "mls"])
@pytest.mark.parametrize(("seed", "k", "m"), [(0, 2, 4), (1, 3, 6), (2, 3, 8), (3, 4, 10), (4, 3, 12)])
def test_random_sets_match_the_two_stage_reference(method, seed, k, m):
    """Unit weights and u_d = u_o (the defaults) on random sets: attainable and unattainable demands."""
    ams, d, _ = random_case(seed, k, m)
    ud = allocate(ams, np.zeros(k), method=method).u[0]  # the reference command u_o
    check_against_reference(ams, d, method, None, np.eye(m), np.eye(k), ud, f"random {k}x{m}")


@pytest.mark.parametrize("method", ["sls", "mls"])
@pytest.mark.parametrize("seed", [10, 11, 12])
def test_random_sets_with_weights_and_a_desired_command(method, seed):
    """Diagonal W_u (mls takes only those), a full W_v and a u_d within the limits."""
    ams, d, rng = random_case(seed, 3, 7)
    w = rng.uniform(0.3, 3.0, 7)
    Wv = np.eye(3) + 0.3 * rng.standard_normal((3, 3))
    ud = rng.uniform(ams.u_min, ams.u_max)
    options = {"Wu": w.tolist(), "Wv": Wv.tolist(), "ud": ud.tolist()}
    check_against_reference(ams, d, method, options, np.diag(w), Wv, ud, f"weighted seed {seed}")


def test_sls_takes_a_full_Wu_and_mls_refuses_it():
    ams, d, rng = random_case(20, 3, 6)
    Wu = np.eye(6) + 0.2 * rng.standard_normal((6, 6))
    ud = allocate(ams, np.zeros(3), method="sls").u[0]
    check_against_reference(ams, d, "sls", {"Wu": Wu}, Wu, np.eye(3), ud, "full Wu")
    with pytest.raises(InputError) as info:
        allocate(ams, d, method="mls", options={"Wu": Wu})
    assert_message(info, "Wu", "'mls'", "diagonal")


@pytest.mark.parametrize("method", ["sls", "mls"])
@pytest.mark.parametrize("name", builtin_sets())
def test_built_in_sets_match_the_reference(method, name):
    """The built-in sets, some with parallel or coplanar effectors (rotor8's pairs), where stage 1 has many
    minimisers outside the AMS and phase 2 must pick the one nearest u_d."""
    ams = load_set(name)
    rng = np.random.default_rng(7)
    inside = rng.uniform(ams.u_min, ams.u_max, (20, ams.m)) @ ams.B.T - ams.origin
    outside = rng.standard_normal((20, ams.k)) * ams.size
    d = np.vstack([inside, outside])
    ud = allocate(ams, np.zeros(ams.k), method=method).u[0]
    check_against_reference(ams, d, method, None, np.eye(ams.m), np.eye(ams.k), ud, name)


def test_coplanar_effectors_named_case():
    """``parallel-columns``: two identical columns share their demand equally at u_d = 0 (stage 2 decides)."""
    B = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    ams = AttainableMomentSet(B, -np.ones(3), np.ones(3))
    d = np.array([[1.0, 0.5], [3.0, 0.0], [-2.0, 2.0]])
    for method in ("sls", "mls"):
        res = allocate(ams, d, method=method)
        # inside: each twin takes half; outside: both twins saturate, the third meets its channel or clips at its bound
        assert_allclose(res.u, [[0.5, 0.5, 0.5], [1.0, 1.0, 0.0], [-1.0, -1.0, 1.0]], rtol=0, atol=1e-14, err_msg=method)
        assert res.status.tolist() == ["met", "unmet", "unmet"]


def test_sls_and_mls_answer_alike_and_differ_in_path():
    """One problem, two algorithms: the same commands (to rounding), while a weighted W_u changes mls's iterates."""
    ams, d, rng = random_case(30, 3, 8)
    w = rng.uniform(0.2, 5.0, 8)
    a = allocate(ams, d, method="sls", options={"Wu": w})
    b = allocate(ams, d, method="mls", options={"Wu": w})
    assert_allclose(a.u, b.u, rtol=0, atol=1e-10 * float(np.max(ams.u_max - ams.u_min)))
    assert np.any(a.iterations != b.iterations)
