"""The active-set WLS solver (:mod:`alloc.allocation.wls`): iterations, step cuts and the KKT test by hand, option checks.

Every expected number below is derived in the test's docstring from the problem data (B = I, where each
effector makes one channel, gamma = 1), not from the code under test.  "exact" means the arithmetic
involved is exact in binary floating point (halves, quarters, zero residuals) and is compared with
``atol=0``; other tolerances are stated per assertion.  The optimum against independent solvers is in
``test_wls_optimal.py`` (BVLS) and ``test_allocators.py`` (Clarabel).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import assert_message, identity_set
from numpy.testing import assert_allclose, assert_array_equal

from alloc.allocation import WlsOptions, allocate
from alloc.allocation.allocate import Prepared
from alloc.allocation.wls import WlsSetup, gradient_tolerance, kkt_optimal, wls_allocate, wls_setup
from alloc.errors import InputError, ShapeError


def wls_problem(lo, hi, **options):
    """The BoxProblem and WlsSetup of B = I, gamma = 1 (A = [I; I]), origin 0."""
    prep = Prepared(identity_set(lo, hi), "wls", WlsOptions(gamma=1.0, **options))
    return prep.problem, prep.wls


# B = I, W_u = W_v = I, u_d = 0, gamma = 1: min |u - d|^2 + |u|^2, unconstrained optimum u* = d / 2,
# decoupled per effector.  Limits lo = (-1, -2, -1), hi = (3, 2, 1): the middle is (1, 0, 0).
LO3, HI3 = (-1.0, -2.0, -1.0), (3.0, 2.0, 1.0)


def test_wls_step_is_cut_at_the_first_bound_then_optimal():
    """d = (8, 1, 0), u* = (4, 0.5, 0).  From the middle (1, 0, 0) the step p = (3, 0.5, 0) meets u_0 = 3
    at alpha = 2/3 (u_1 = 1/3; u_2 does not move): after one iteration u = (3, 1/3, 0), W = (+1, 0, 0), not
    converged.  The second iteration solves u_1, u_2 with u_0 = 3 fixed: (0.5, 0); the multiplier of u_0 is
    (8 - 3) + (0 - 3) = 2 >= 0, so that is the optimum, reached in two iterations."""
    prob, _ = wls_problem(LO3, HI3)
    d = np.array([[8.0, 1.0, 0.0]])
    one = WlsSetup(prob, WlsOptions(gamma=1.0, max_iter=1))
    u, it, W, done, optimal = wls_allocate(prob, d, one)
    assert_allclose(u, [[3.0, 1.0 / 3.0, 0.0]], rtol=0, atol=1e-15)
    assert_array_equal(it, [1])
    assert_array_equal(W, [[1, 0, 0]])
    assert_array_equal(done, [False])
    assert W.dtype == np.int8 and it.dtype == np.int64
    two = WlsSetup(prob, WlsOptions(gamma=1.0, max_iter=2))
    u, it, W, done, optimal = wls_allocate(prob, d, two)
    assert_array_equal(u, [[3.0, 0.5, 0.0]])
    assert_array_equal(it, [2])
    assert_array_equal(done, [True])
    res = allocate(identity_set(LO3, HI3), d, method="wls", options=WlsOptions(gamma=1.0, max_iter=1))
    assert list(res.status) == ["max_iter"]


def test_wls_start_points_are_clipped_into_the_limits():
    """u0 = (0, -10, 0) starts at (0, -2, 0): p = (4, 2.5, 0), cut at alpha = 3/4: u = (3, -0.125, 0).
    u0 = (0, 10, 0) starts at (0, 2, 0): p = (4, -1.5, 0), alpha = 3/4: u = (3, 0.875, 0)."""
    prob, _ = wls_problem(LO3, HI3)
    one = WlsSetup(prob, WlsOptions(gamma=1.0, max_iter=1))
    d = np.array([[8.0, 1.0, 0.0]] * 2)
    u, it, W, _, _ = wls_allocate(prob, d, one, u0=[[0.0, -10.0, 0.0], [0.0, 10.0, 0.0]])
    assert_allclose(u, [[3.0, -0.125, 0.0], [3.0, 0.875, 0.0]], rtol=0, atol=1e-15)
    assert_array_equal(it, [1, 1])
    assert_array_equal(W, [[1, 0, 0], [1, 0, 0]])
    u, *_ = wls_allocate(prob, d[:1], one, u0=[0.0, -10.0, 0.0])  # the (m,) form, broadcast
    assert_allclose(u, [[3.0, -0.125, 0.0]], rtol=0, atol=1e-15)


def test_wls_free_effector_at_its_limit_with_no_step_does_not_cut():
    """u_d = (0, 0, 1), u0 = (1, 0, 1), d = (8, 1, 1): u* = (d + u_d)/2 = (4, 0.5, 1); u_2 sits at hi = 1 with an
    exactly zero step (both of its residuals are 0) and must not limit the step: p = (3, 0.5, 0) is cut by u_0
    at alpha = 2/3: u = (3, 1/3, 1)."""
    prob, _ = wls_problem(LO3, HI3, ud=[0.0, 0.0, 1.0])
    one = WlsSetup(prob, WlsOptions(gamma=1.0, max_iter=1, ud=[0.0, 0.0, 1.0]))
    u, it, W, _, _ = wls_allocate(prob, np.array([[8.0, 1.0, 1.0]]), one, u0=[1.0, 0.0, 1.0])
    assert_allclose(u, [[3.0, 1.0 / 3.0, 1.0]], rtol=0, atol=1e-15)
    assert_array_equal(W, [[1, 0, 0]])
    assert_array_equal(it, [1])


def test_wls_working_set_start_puts_effectors_on_their_bounds():
    """W0 = (+1, 0, 0): u_0 starts at hi = 3; u_1, u_2 solve to (0.5, 0) and u_0's multiplier is 2 >= 0:
    optimal in one iteration.  W0 = (-1, 0, 0): u_0 starts at lo = -1, its multiplier -((8 + 1) + 1) = -10
    frees it: after one iteration u = (-1, 0.5, 0), W = 0, not converged."""
    prob, _ = wls_problem(LO3, HI3)
    one = WlsSetup(prob, WlsOptions(gamma=1.0, max_iter=1))
    d = np.array([[8.0, 1.0, 0.0]])
    u, it, W, done, optimal = wls_allocate(prob, d, one, W0=[1, 0, 0])
    assert_allclose(u, [[3.0, 0.5, 0.0]], rtol=0, atol=1e-15)
    assert_array_equal(done, [True])
    assert_array_equal(it, [1])
    assert W.dtype == np.int8
    u, it, W, done, optimal = wls_allocate(prob, d, one, W0=np.array([[-1, 0, 0]]))
    assert_allclose(u, [[-1.0, 0.5, 0.0]], rtol=0, atol=1e-15)
    assert_array_equal(W, [[0, 0, 0]])
    assert_array_equal(done, [False])


def test_wls_zero_demand_at_a_zero_start_is_optimal_at_once():
    """Cube, demand 0: b = 0, the start u = 0 is the optimum with all multipliers exactly 0 (not negative)."""
    res = allocate(identity_set([-1.0] * 3, [1.0] * 3), [0.0, 0.0, 0.0], method="wls")
    assert list(res.status) == ["met"] and list(res.iterations) == [1]
    assert_array_equal(res.u, [[0.0, 0.0, 0.0]])


def test_wls_multiplier_test_is_absolute():
    """Limits lo = (-2, -10, -10), hi = (2, 10, 10); W0 = (-1, 0, 0) holds u_0 = -2 and the free u_1 = u_2 = 0.
    With d_0 = -4 + delta the multiplier of u_0 is -delta (A = [I; I], b = (d, 0): lambda_0 = -(2 u_0 - d_0)).
    However small, a negative multiplier frees u_0 (QCAT's absolute test): delta = 8e-12 takes two iterations and
    ends free at u_0 = d_0 / 2 = -2 + 4e-12; delta = -8e-12 (a positive multiplier) keeps W after one.  A second
    demand (0, 8, 8) solved at the same time does not change the first one's test."""
    lo, hi = (-2.0, -10.0, -10.0), (2.0, 10.0, 10.0)
    prob, setup = wls_problem(lo, hi)
    u, it, W, done, optimal = wls_allocate(prob, np.array([[-4.0 - 8e-12, 0.0, 0.0]]), setup, W0=[-1, 0, 0])
    assert_array_equal(it, [1])
    assert_array_equal(done, [True])
    assert_array_equal(optimal, [True])
    assert_array_equal(W, [[-1, 0, 0]])
    d = np.array([[-4.0 + 8e-12, 0.0, 0.0], [0.0, 8.0, 8.0]])
    u, it, W, done, optimal = wls_allocate(prob, d, setup, W0=[[-1, 0, 0], [0, 0, 0]])
    assert_array_equal(it, [2, 1])
    assert_array_equal(W, np.zeros((2, 3)))
    assert_array_equal(optimal, [True, True])
    assert_allclose(u, [[-2.0 + 4e-12, 0.0, 0.0], [0.0, 4.0, 4.0]], rtol=0, atol=4e-15)


def test_wls_kkt_check_known_gradients():
    """A = [I; I], b = (d, 0): the gradient is g = 2 u - d.  Limits lo = (-2, -10, -10), hi = (2, 10, 10), so
    s = max(|u|, |lo|, |hi|) = (2, 10, 10) and |b| + |A| s = (|d_0| + 2, 10, 10, 2, 10, 10); at d_0 = -4 + delta its
    norm is sqrt(440), every column of A has norm sqrt(2), and the rounding bound is
    tau_j = 2 (6 + 3) eps sqrt(2) sqrt(440) = 36 sqrt(220) eps = 1.19e-13.  At u = (-2, 0, 0) effector 0 is at its
    lower limit and needs g_0 = -delta >= -tau_0: delta = 1e-13 passes, 1e-12 fails, -1 (a positive multiplier)
    passes.  A free effector needs |g_j| <= tau_j: u_1 = 1e-12 with d_1 = 0 has g_1 = 2e-12: it fails.  A command
    beyond a limit fails."""
    lo, hi = np.array([-2.0, -10.0, -10.0]), np.array([2.0, 10.0, 10.0])
    _, setup = wls_problem(lo, hi)
    u = np.array([[-2.0, 0.0, 0.0]] * 3 + [[-2.0, 1e-12, 0.0], [-2.5, 0.0, 0.0]])
    d = np.array([[-4.0 + delta, 0.0, 0.0] for delta in (1e-13, 1e-12, -1.0, -1.0, -1.0)])
    b = setup.rhs(d)
    tau = gradient_tolerance(setup, b[:1], u[:1], lo, hi)[0]
    assert_allclose(tau, np.full(3, 36 * np.sqrt(220.0) * np.finfo(float).eps), rtol=1e-12)  # |d_0| = 4 - 1e-13
    assert_array_equal(kkt_optimal(setup, b, u, lo, hi), [True, False, True, False, False])


def test_wls_weights_and_desired_input_enter_the_solution():
    """B = I, gamma = 1, W_v = diag(1, 2, 1), u_d = (0.5, 0, 0): per effector min (u - u_d)^2 + w^2 (u - d)^2,
    u = (u_d + w^2 d) / (1 + w^2): d = (1, 1, 0.5) gives u = (0.75, 0.8, 0.25)."""
    ams = identity_set([-1.0] * 3, [1.0] * 3)
    res = allocate(ams, [1.0, 1.0, 0.5], method="wls", options=WlsOptions(gamma=1.0, Wv=[1.0, 2.0, 1.0], ud=[0.5, 0.0, 0.0]))
    assert_allclose(res.u, [[0.75, 0.8, 0.25]], rtol=1e-15)
    full = allocate(ams, [1.0, 1.0, 0.5], method="wls", options=WlsOptions(gamma=1.0, Wv=np.diag([1.0, 2.0, 1.0]), Wu=[[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]))
    assert_allclose(full.u, [[0.5, 0.8, 0.25]], rtol=1e-15)  # u_d = u_o = 0
    setup = wls_setup(Prepared(ams, "wls", None).problem, WlsOptions(gamma=4.0))
    assert setup.gamma == 4.0 and setup.max_iter >= 1
    assert_allclose(setup.A, np.vstack([2.0 * np.eye(3), np.eye(3)]), rtol=0, atol=0)


def test_wls_no_warnings_when_steps_divide_by_zero():
    """The step cut divides by zero steps (u_2 of d = (8, 1, 0)) and 0/0 at a fixed bound (u_0 held at lo while
    u_1 = 4 > 2 cuts the step of d = (-9, 8, 0)): no RuntimeWarning."""
    prob, setup = wls_problem(LO3, HI3)
    with warnings.catch_warnings(action="error"):
        wls_allocate(prob, np.array([[8.0, 1.0, 0.0], [-9.0, 8.0, 0.0]]), setup, W0=[[0, 0, 0], [-1, 0, 0]])


# ------------------------------------------------------------------------------- option checks
@pytest.mark.parametrize(
    "options,error,parts",
    [
        ({"gamma": float("nan")}, InputError, ("gamma", "finite", "nan")),
        ({"gamma": -1.0}, InputError, ("gamma", "positive", "-1")),
        ({"max_iter": 0}, InputError, ("max_iter", "positive integer", "0")),
        ({"max_iter": 2.5}, InputError, ("max_iter", "positive integer", "2.5")),
        ({"max_iter": True}, InputError, ("max_iter", "positive integer", "True")),
        ({"Wu": np.diag([1.0, 1.0, 0.0])}, InputError, ("Wu", "non-singular", "every effector weighted", "rank-deficient")),
        ({"Wu": [1.0, 2.0]}, ShapeError, ("Wu", "length 2", "3")),
        ({"Wu": np.ones((1, 3, 3))}, ShapeError, ("Wu", "2-D", "(1, 3, 3)")),
        ({"Wv": np.eye(2)}, ShapeError, ("Wv", "(2, 2)", "(3, 3)", "length 3")),
        ({"Wv": [1.0, 2.0]}, ShapeError, ("Wv", "length 2", "3")),
        ({"ud": [1.0, 2.0]}, ShapeError, ("ud", "length 2", "3")),
        ({"u0": [1.0, 2.0]}, ShapeError, ("u0", "length 2", "3")),
        ({"u0": np.zeros((2, 3))}, ShapeError, ("u0", "(2, 3)", "(3,)", "(1, 3)")),
        ({"u0": [[np.inf, 0.0, 0.0]]}, InputError, ("u0", "finite")),
        ({"W0": [1, 0]}, ShapeError, ("W0", "length 2", "3")),
        ({"W0": [2, 0, 0]}, InputError, ("W0", "-1 (at u_min)", "0 (free)", "+1 (at u_max)")),
    ],
)
def test_wls_option_messages(options, error, parts):
    with pytest.raises(error) as info:
        allocate(identity_set([-1.0] * 3, [1.0] * 3), [0.1, 0.0, 0.0], method="wls", options=options)
    assert_message(info, *parts)


@pytest.mark.parametrize("name", ["u0", "W0"])
def test_wls_start_option_text_names_the_option(name):
    with pytest.raises(InputError) as info:
        allocate(identity_set([-1.0] * 3, [1.0] * 3), [0.1, 0.0, 0.0], method="wls", options={name: ["a", "b", "c"]})
    assert_message(info, name, "'a'")
