"""``"dynamic"`` (Härkegård 2002) against a QP reference written on the cost as the paper states it.

The reference minimises ``||W1 (u - us)||^2 + ||W2 (u - u_prev)||^2`` (its own P and q, not the allocator's
``R``, ``u_d`` reformulation) subject to ``W_v B u = y*`` and the box by Clarabel, with ``y*`` the best attainable
moment from scipy's BVLS (``B u* = v`` when the demand is attainable).  The solution is unique, so commands must
agree; tolerance 2e-7 of the largest range (Clarabel's 1e-12 gaps on unit-scale sets), moment errors 1e-9 of the
set's size.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose
from qp_reference import best_moment, box_qp

from alloc import AttainableMomentSet
from alloc.allocation import allocate, simulate
from alloc.errors import InputError
from alloc.runtime.files import load_set

pytest.importorskip("clarabel")


def reference(B, v, lo, hi, W1, W2, us, u_prev, Wv):
    A = Wv @ B
    y = best_moment(A, Wv @ v, lo, hi)
    Pm = 2.0 * (W1.T @ W1 + W2.T @ W2)
    q = -2.0 * (W1.T @ W1 @ us + W2.T @ W2 @ u_prev)
    return box_qp(Pm, q, A, y, lo, hi)


def random_set(seed, k=3, m=7):
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((k, m))
    lo, hi = -rng.uniform(0.2, 1.5, m), rng.uniform(0.2, 1.5, m)
    return AttainableMomentSet(B, lo, hi), rng


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_batch_matches_the_qp_reference(seed):
    """Random W1, W2 (diagonal and full), us, u_prev and W_v; demands inside and outside the AMS."""
    ams, rng = random_set(seed)
    m, k = ams.m, ams.k
    W1 = np.diag(rng.uniform(0.2, 2.0, m)) if seed % 2 else rng.standard_normal((m, m)) + 2 * np.eye(m)
    W2 = np.diag(rng.uniform(0.5, 5.0, m))
    us = rng.uniform(ams.u_min, ams.u_max) * 0.5
    u_prev = rng.uniform(ams.u_min, ams.u_max)
    Wv = np.eye(k) + 0.2 * rng.standard_normal((k, k))
    d = np.vstack([rng.uniform(ams.u_min, ams.u_max, (30, m)) @ ams.B.T, rng.standard_normal((30, k)) * ams.size])
    options = {"W1": W1, "W2": W2, "us": us, "u_prev": u_prev, "Wv": Wv}
    res = allocate(ams, d, method="dynamic", options=options)
    ref = np.array([reference(ams.B, row, ams.u_min, ams.u_max, W1, W2, us, u_prev, Wv) for row in d])
    span = float(np.max(ams.u_max - ams.u_min))
    assert set(res.status.tolist()) <= {"met", "unmet"}
    assert_allclose(res.u, ref, rtol=0, atol=2e-7 * span)
    assert_allclose(res.error, np.linalg.norm(ref @ ams.B.T - d, axis=1), rtol=0, atol=1e-9 * ams.size)
    assert np.all(res.status[:30] == "met")  # attainable demands are met exactly, whatever the weights


def test_simulate_uses_the_previous_frame_as_u_prev():
    """Each frame of a rate-limited run equals the reference QP with u_prev = the previous frame's command and the
    frame's bounds; W2 >> W1 makes the command move slowly toward us, a filter (the paper's point)."""
    ams = load_set("rotor8")
    m, k = ams.m, ams.k
    t = np.arange(60) * 0.02
    lam = 0.3 * ams.support(np.eye(k))
    demands = np.stack([lam[0] * np.sin(4 * t), lam[1] * np.sign(np.sin(6 * t)), lam[2] * np.cos(3 * t)], axis=1)
    W1, W2 = np.eye(m), 10.0 * np.eye(m)
    rates = np.full(m, 3.0)
    sim = simulate(ams, demands, method="dynamic", options={"W1": np.ones(m), "W2": np.full(m, 10.0)},
                   rate_limits=rates, dt=0.02)
    us = allocate(ams, np.zeros(k), method="dynamic").u[0]
    u_prev = allocate(ams, demands[:1], method="dynamic", options={"W1": np.ones(m), "W2": np.full(m, 10.0)}).u[0]
    span = float(np.max(ams.u_max - ams.u_min))
    for i in range(demands.shape[0]):
        lo, hi = sim.lower[i], sim.upper[i]
        ref = reference(ams.B, ams.origin + demands[i], lo, hi, W1, W2, us, u_prev, np.eye(k))
        assert_allclose(sim.u[i], ref, rtol=0, atol=2e-7 * span, err_msg=f"frame {i}")
        u_prev = sim.u[i]
    assert np.all(np.abs(np.diff(sim.u, axis=0)) <= 3.0 * 0.02 * (1 + 1e-12))


def test_without_W2_it_is_static_sequential_least_squares():
    """W2 = 0: the cost is ||W1 (u - us)||^2 alone, the problem of "sls" with Wu = W1, ud = us."""
    ams, rng = random_set(9)
    w = rng.uniform(0.5, 2.0, ams.m)
    us = rng.uniform(ams.u_min, ams.u_max)
    d = rng.standard_normal((50, ams.k)) * 0.5 * ams.size
    a = allocate(ams, d, method="dynamic", options={"W1": w, "W2": np.zeros(ams.m), "us": us, "u_prev": ams.u_max})
    b = allocate(ams, d, method="sls", options={"Wu": w, "ud": us})
    assert_allclose(a.u, b.u, rtol=0, atol=1e-10 * float(np.max(ams.u_max - ams.u_min)))


def test_weights_must_make_the_cost_definite():
    ams, _ = random_set(4)
    with pytest.raises(InputError) as info:
        allocate(ams, np.zeros(3), method="dynamic", options={"W1": np.zeros(7), "W2": np.r_[np.ones(6), 0.0]})
    assert_message(info, "W1'W1 + W2'W2", "positive definite", "every effector weighted by W1 or W2")
