"""Value tests of the allocators' internals: known answers derived by hand, messages, dtypes, edge branches.

Every expected number below is derived in the test's docstring or comment from
the problem data (mostly B = I, where each effector makes one channel), not
from the code under test.  Tolerances are stated per assertion; "exact" means
the arithmetic involved is exact in binary floating point (halves, quarters,
zero residuals) and is compared with ``atol=0``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import alloc.allocation.direct as direct_module
from alloc import AttainableMomentSet
from alloc.allocation import (
    DaisyOptions,
    PinvOptions,
    RpiOptions,
    WlsOptions,
    acai,
    allocate,
    direct_allocation,
    frame_bounds,
)
from alloc.allocation._core import group_rows, reference_command
from alloc.allocation.acai import distance_to_set
from alloc.allocation.allocate import Prepared
from alloc.allocation.pseudo import daisy_allocate, pinv_allocate, redistribute_allocate
from alloc.allocation.wls import WlsSetup, gradient_tolerance, kkt_optimal, wls_allocate, wls_setup
from alloc.errors import BoundsError, InputError, ShapeError

SQRT2 = np.sqrt(2.0)


def box(lo, hi, origin=None) -> AttainableMomentSet:
    """B = I with the given limits: effector j makes channel j alone."""
    lo = np.asarray(lo, float)
    return AttainableMomentSet(np.eye(lo.size), lo, np.asarray(hi, float), origin=origin)


def wls_problem(lo, hi, **options):
    """The BoxProblem and WlsSetup of B = I, gamma = 1 (A = [I; I]), origin 0."""
    prep = Prepared(box(lo, hi), "wls", WlsOptions(gamma=1.0, **options))
    return prep.problem, prep.wls


def strict():
    """A context in which any numpy RuntimeWarning is an error."""
    ctx = warnings.catch_warnings()
    ctx.__enter__()
    warnings.simplefilter("error")
    return ctx


# ----------------------------------------------------------------------------------- WLS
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
    res = allocate(box(LO3, HI3), d, method="wls", options=WlsOptions(gamma=1.0, max_iter=1))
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
    res = allocate(box([-1.0] * 3, [1.0] * 3), [0.0, 0.0, 0.0], method="wls")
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
    ams = box([-1.0] * 3, [1.0] * 3)
    res = allocate(ams, [1.0, 1.0, 0.5], method="wls", options=WlsOptions(gamma=1.0, Wv=[1.0, 2.0, 1.0], ud=[0.5, 0.0, 0.0]))
    assert_allclose(res.u, [[0.75, 0.8, 0.25]], rtol=1e-15)
    full = allocate(ams, [1.0, 1.0, 0.5], method="wls", options=WlsOptions(gamma=1.0, Wv=np.diag([1.0, 2.0, 1.0]), Wu=[[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]))
    assert_allclose(full.u, [[0.5, 0.8, 0.25]], rtol=1e-15)  # u_d = u_o = 0
    setup = wls_setup(Prepared(ams, "wls", None).problem, WlsOptions(gamma=4.0))
    assert setup.gamma == 4.0 and setup.max_iter >= 1
    assert_allclose(setup.A, np.vstack([2.0 * np.eye(3), np.eye(3)]), rtol=0, atol=0)


@pytest.mark.parametrize(
    "options,error,pattern",
    [
        ({"gamma": float("nan")}, InputError, r"^gamma must be finite"),
        ({"gamma": -1.0}, InputError, r"^gamma must be positive; got -1$"),
        ({"max_iter": 0}, InputError, r"^max_iter must be a positive integer; got 0$"),
        ({"max_iter": 2.5}, InputError, r"^max_iter must be a positive integer; got 2.5$"),
        ({"max_iter": True}, InputError, r"^max_iter must be a positive integer; got True$"),
        ({"Wu": np.diag([1.0, 1.0, 0.0])}, InputError, r"^Wu must be non-singular \(every effector weighted\); got a rank-deficient matrix$"),
        ({"Wu": [1.0, 2.0]}, ShapeError, r"^Wu has length 2; expected 3$"),
        ({"Wu": np.ones((1, 3, 3))}, ShapeError, r"^Wu must be 2-D"),
        ({"Wv": np.eye(2)}, ShapeError, r"^Wv has shape \(2, 2\); expected \(3, 3\) or a vector of length 3$"),
        ({"Wv": [1.0, 2.0]}, ShapeError, r"^Wv has length 2; expected 3$"),
        ({"ud": [1.0, 2.0]}, ShapeError, r"^ud has length 2; expected 3$"),
        ({"u0": [1.0, 2.0]}, ShapeError, r"^u0 has length 2; expected 3$"),
        ({"u0": np.zeros((2, 3))}, ShapeError, r"^u0 has shape \(2, 3\); expected \(3,\) or \(1, 3\)$"),
        ({"u0": [[np.inf, 0.0, 0.0]]}, InputError, r"^u0 must be finite$"),
        ({"W0": [1, 0]}, ShapeError, r"^W0 has length 2; expected 3$"),
        ({"W0": [2, 0, 0]}, InputError, r"^W0 entries must be -1 \(at u_min\), 0 \(free\) or \+1 \(at u_max\)$"),
    ],
)
def test_wls_option_messages(options, error, pattern):
    with pytest.raises(error, match=pattern):
        allocate(box([-1.0] * 3, [1.0] * 3), [0.1, 0.0, 0.0], method="wls", options=options)


def test_wls_no_warnings_when_steps_divide_by_zero():
    """The step cut divides by zero steps (u_2 of d = (8, 1, 0)) and 0/0 at a fixed bound (u_0 held at lo while
    u_1 = 4 > 2 cuts the step of d = (-9, 8, 0)): no RuntimeWarning."""
    prob, setup = wls_problem(LO3, HI3)
    ctx = strict()
    try:
        wls_allocate(prob, np.array([[8.0, 1.0, 0.0], [-9.0, 8.0, 0.0]]), setup, W0=[[0, 0, 0], [-1, 0, 0]])
    finally:
        ctx.__exit__(None, None, None)


# --------------------------------------------------------------------------- pseudo-inverse
def test_pinv_scale_measures_the_room_from_the_reference():
    """B = I, origin (0.5, 0, 0), so u_o = (0.5, 0, 0): room up (0.5, 1, 1), room down (-1.5, -1, -1).
    d = (1, 0.5, 0): s = min(0.5/1, 1/0.5) = 0.5, u = (1, 0.25, 0).  d = (-2, 0.5, 0): s = min(1.5/2, 2) = 0.75,
    u = (-1, 0.375, 0).  d = (0.8, 0, 0): s = 0.5/0.8 = 0.625, u = (1, 0, 0).  The zero components limit nothing."""
    ams = box([-1.0] * 3, [1.0] * 3, origin=[0.5, 0.0, 0.0])
    d = np.array([[1.0, 0.5, 0.0], [-2.0, 0.5, 0.0], [0.8, 0.0, 0.0]])
    res = allocate(ams, d, method="pinv", options=PinvOptions(saturation="scale"))
    assert_allclose(res.u, [[1.0, 0.25, 0.0], [-1.0, 0.375, 0.0], [1.0, 0.0, 0.0]], rtol=0, atol=1e-15)
    assert_array_equal(res.iterations, [1, 1, 1])


def test_pinv_scale_with_the_reference_on_a_limit():
    """Origin (1, 0, 0) on the face u_0 = 1: u_o = (1, 0, 0) has no room up along u_0, but a demand with no
    u_0 component is scaled by its own room only: d = (0, 2, 0) gives s = 0.5, u = (1, 1, 0)."""
    ams = box([-1.0] * 3, [1.0] * 3, origin=[1.0, 0.0, 0.0])
    res = allocate(ams, [[0.0, 2.0, 0.0], [0.0, 0.0, -0.5]], method="pinv", options=PinvOptions(saturation="scale"))
    assert_allclose(res.u, [[1.0, 1.0, 0.0], [1.0, 0.0, -0.5]], rtol=0, atol=1e-15)
    prep = Prepared(ams, "pinv", {"saturation": "scale"})
    ctx = strict()
    try:
        u, it = pinv_allocate(prep.problem, np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 0.0]]), "scale")
        uc, itc = pinv_allocate(prep.problem, np.array([[0.0, 2.0, 0.0]] * 5), "clip")
    finally:
        ctx.__exit__(None, None, None)
    assert_allclose(u, [[1.0, 1.0, 0.0], [1.0, 0.0, 0.0]], rtol=0, atol=1e-15)
    assert it.dtype == np.int64 and it.shape == (2,)
    assert itc.dtype == np.int64 and itc.shape == (5,)
    assert_allclose(uc, [[1.0, 1.0, 0.0]] * 5, rtol=0, atol=1e-15)


def test_pinv_scale_with_frame_bounds_excluding_the_reference():
    """Frame bounds that do not contain u_o = 0 (a rate-limited frame): no room, s = 0, u = u_o clipped.
    hi = (-0.2, 1, 1), d = (1, 1, 0): u = (-0.2, 0, 0).  lo = (0.2, -1, -1), d = (-1, 1, 0): u = (0.2, 0, 0)."""
    prep = Prepared(box([-1.0] * 3, [1.0] * 3), "pinv", {"saturation": "scale"})
    out = prep.solve(np.array([[1.0, 1.0, 0.0]]), lo=np.array([-1.0, -1.0, -1.0]), hi=np.array([-0.2, 1.0, 1.0]))
    assert_array_equal(out.u, [[-0.2, 0.0, 0.0]])
    out = prep.solve(np.array([[-1.0, 1.0, 0.0]]), lo=np.array([0.2, -1.0, -1.0]), hi=np.array([1.0, 1.0, 1.0]))
    assert_array_equal(out.u, [[0.2, 0.0, 0.0]])


# B = [1 2 4] (k = 1 would be refused; a second, unused channel row of zeros plus an independent effector
# keeps the set full-dimensional): rows (1, 2, 4, 0) and (0, 0, 0, 1).
B_RPI = np.array([[1.0, 2.0, 4.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
LO_RPI, HI_RPI = np.array([-1.0, -0.7, -1.0, -1.0]), np.array([1.0, 0.7, 1.0, 1.0])


@pytest.mark.parametrize("method", ["rpi", "cgi"])
def test_redistribution_two_passes_known_answer(method):
    """Demand (6, 0): pinv gives (6, 12, 24)/21 = (0.286, 0.571, 1.143, 0); u_2 saturates at 1 and the missing
    0.571 goes to u_0, u_1 along (1, 2)/5: (0.4, 0.8).  u_1 now exceeds 0.7: it saturates and u_0 takes the
    rest, 6 - 1.4 - 4 = 0.6.  u = (0.6, 0.7, 1, 0), met, 3 solves.  (-6, 0) is the mirror image.
    A small demand (0.21, 0) is met by pinv alone (one solve) and is not touched by the other rows' passes.
    (10, 0) is beyond the set (max 6.4): pinv (10, 20, 40)/21 breaks u_1 and u_2 at once; u_0 then takes the
    missing 4.12 and saturates; the last free effector (channel 1's) has nothing to add: u = (1, 0.7, 1, 0),
    error 3.6, 3 solves."""
    ams = AttainableMomentSet(B_RPI, LO_RPI, HI_RPI)
    d = np.array([[6.0, 0.0], [-6.0, 0.0], [0.21, 0.0], [10.0, 0.0]])
    res = allocate(ams, d, method=method)
    expected = [[0.6, 0.7, 1.0, 0.0], [-0.6, -0.7, -1.0, 0.0], [0.01, 0.02, 0.04, 0.0], [1.0, 0.7, 1.0, 0.0]]
    assert_allclose(res.u, expected, rtol=0, atol=1e-14)
    assert_array_equal(res.iterations, [3, 3, 1, 3])
    assert list(res.status) == ["met", "met", "met", "unmet"]
    assert res.error[3] == pytest.approx(3.6, rel=1e-14)
    one = allocate(ams, d[:1], method=method, options=RpiOptions(max_iter=1) if method == "rpi" else {"max_iter": 1})
    # one pass: the clipped iterate (0.4, 0.7, 1, 0) with error 0.2 is the best so far
    assert_allclose(one.u, [[0.4, 0.7, 1.0, 0.0]], rtol=0, atol=1e-14)
    assert_array_equal(one.iterations, [2])
    prep = Prepared(ams, method, None)
    u, it = redistribute_allocate(prep.problem, d, mode=method, max_iter=4)
    assert it.dtype == np.int64
    assert_allclose(u, expected, rtol=0, atol=1e-14)


# ------------------------------------------------------------------------------------ daisy
def test_daisy_starts_from_the_reference_clipped_into_the_frame():
    """B = [[1, 1], [0, 0]] + an extra effector for channel 2; groups [[0], [1, 2]].  Frame lo = (-1, 0.5, -1):
    the start is u_o = 0 clipped, (0, 0.5, 0); group 0 makes what is left of 0.6: u_0 = 0.1.
    Frame hi = (1, -0.5, 1), demand -0.6: start (0, -0.5, 0), u_0 = -0.1."""
    B = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    ams = AttainableMomentSet(B, -np.ones(3), np.ones(3))
    prep = Prepared(ams, "daisy", DaisyOptions(groups=[[0], [1, 2]]))
    out = prep.solve(np.array([[0.6, 0.0]]), lo=np.array([-1.0, 0.5, -1.0]), hi=np.ones(3))
    assert_allclose(out.u, [[0.1, 0.5, 0.0]], rtol=0, atol=1e-15)
    out = prep.solve(np.array([[-0.6, 0.0]]), lo=-np.ones(3), hi=np.array([1.0, -0.5, 1.0]))
    assert_allclose(out.u, [[-0.1, -0.5, 0.0]], rtol=0, atol=1e-15)
    _u, it = daisy_allocate(prep.problem, np.zeros((4, 2)), prep.kernel.groups)
    assert it.dtype == np.int64 and list(it) == [2] * 4


@pytest.mark.parametrize(
    "groups,pattern",
    [
        (None, r"^method 'daisy' needs options.groups: effector index groups in priority order$"),
        (5, r"^groups must be a sequence of index sequences; got int$"),
        ("01", r"^groups must be a sequence of index sequences; got str$"),
        ([5], r"^groups\[0\] must be a sequence of effector indices; got int$"),
        ([[0], []], r"^groups\[1\] is empty; every group needs at least one effector$"),
        ([[0.0, 1.0]], r"^groups\[0\] must hold integers; got float64$"),
        ([[0], [4]], r"^groups\[1\] has effector index 4; expected 0 <= index < 4$"),
        ([[-1, 2]], r"^groups\[0\] has effector index -1; expected 0 <= index < 4$"),
        ([[0, 1], [1]], r"^groups must be disjoint; effector 1 appears twice \(again in group 1\)$"),
        ([], r"^groups is empty; expected at least one effector group$"),
    ],
)
def test_daisy_group_messages(groups, pattern):
    ams = AttainableMomentSet(np.array([[1.0, 0, 1, 0], [0, 1.0, 0, 1]]), -np.ones(4), np.ones(4))
    with pytest.raises(InputError, match=pattern):
        allocate(ams, [0.1, 0.0], method="daisy", options={"groups": groups})


# -------------------------------------------------------------------- reference command (_core)
def test_reference_u_from_the_default_preference_in_the_limits():
    """B = [1 1], origin 1.  Limits [0.5, 1] x [0.1, 1]: u_pref = 0 moved into them is (0.5, 0.1) and
    u_o = (0.5, 0.1) + (1 - 0.6)/2 (1, 1) = (0.7, 0.3).  Limits [-1, -0.5] x [-1, -0.1], origin -1:
    u_pref = (-0.5, -0.1), u_o = (-0.7, -0.3).  An explicit u_pref = (1, 0.2) gives (0.9, 0.1)."""
    B = np.array([[1.0, 1.0]])
    w = np.ones(2)
    u = reference_command(B, np.array([0.5, 0.1]), np.ones(2), np.array([1.0]), w, None)
    assert_allclose(u, [0.7, 0.3], rtol=0, atol=1e-15)
    u = reference_command(B, -np.ones(2), np.array([-0.5, -0.1]), np.array([-1.0]), w, None)
    assert_allclose(u, [-0.7, -0.3], rtol=0, atol=1e-15)
    u = reference_command(B, np.array([0.5, 0.1]), np.ones(2), np.array([1.0]), w, [1.0, 0.2])
    assert_allclose(u, [0.9, 0.1], rtol=0, atol=1e-15)
    with pytest.raises(ShapeError, match=r"^u_pref has length 1; expected 2$"):
        reference_command(B, np.zeros(2), np.ones(2), np.array([1.0]), w, [1.0])


def test_reference_u_on_a_limit_is_the_projection_itself():
    """B = I (exact pseudo-inverse), limits [0.25, 1]^2, origin (0.25, 0.5): u_pref = 0 moved into the limits is
    (0.25, 0.25) and u_o = (0.25, 0.5) lies exactly on the lower limit of u_0: admissible, taken as it is.
    Limits [0, 0.75]^2, origin (0.75, 0.5): u_o = (0.75, 0.5) exactly on the upper limit of u_0."""
    B = np.eye(2)
    u = reference_command(B, np.full(2, 0.25), np.ones(2), np.array([0.25, 0.5]), np.ones(2), None)
    assert_array_equal(u, [0.25, 0.5])
    u = reference_command(B, np.zeros(2), np.full(2, 0.75), np.array([0.75, 0.5]), np.ones(2), None)
    assert_array_equal(u, [0.75, 0.5])


def test_nearest_feasible_reference_with_an_upper_limit_active(capfd):
    """B = [1 1 1], origin 1.5, limits [0, 1] x [0, 1] x [0, 0.1], weights (1, 2, 1), u_pref = 0.  The weighted
    projection (0.6, 0.3, 0.6) breaks u_2 <= 0.1; the nearest admissible command has u_2 = 0.1 and shares the
    remaining 1.4 as 1/w: (14/15, 7/15, 0.1) (KKT: 2 w_j u_j = 28/15 for the free ones, 0.2 < 28/15 for u_2).
    Nothing is printed by the QP solver."""
    B = np.array([[1.0, 1.0, 1.0]])
    u = reference_command(B, np.zeros(3), np.array([1.0, 1.0, 0.1]), np.array([1.5]), np.array([1.0, 2.0, 1.0]), None)
    assert_allclose(u, [14 / 15, 7 / 15, 0.1], rtol=0, atol=1e-12)
    assert np.all(u >= 0.0) and np.all(u <= [1.0, 1.0, 0.1])
    assert abs(float((B @ u)[0]) - 1.5) <= 4e-16
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_nearest_feasible_reference_with_a_lower_limit_active():
    """B = [1 1 1], origin 0.3, limits [0, 1] x [0, 1] x [0.2, 1], u_pref = (0.5, 0.5, 0): the projection
    (0.267, 0.267, -0.233) breaks u_2 >= 0.2; the nearest admissible command is (0.05, 0.05, 0.2)
    (KKT: u_j - pref_j = -0.45 for the free ones; for u_2, 0.2 - 0 = 0.2 > -0.45, pushed down onto its limit)."""
    B = np.array([[1.0, 1.0, 1.0]])
    lo, hi = np.array([0.0, 0.0, 0.2]), np.ones(3)
    u = reference_command(B, lo, hi, np.array([0.3]), np.ones(3), [0.5, 0.5, 0.0])
    assert_allclose(u, [0.05, 0.05, 0.2], rtol=0, atol=1e-12)
    assert np.all(u >= lo) and np.all(u <= hi)
    assert abs(float((B @ u)[0]) - 0.3) <= 2e-16


def test_nearest_feasible_reference_off_centre_box_two_channels():
    """B = I (2 x 2) plus a third effector on channel 0: B = [[1, 0, 1], [0, 1, 0]], limits u_0 in [2, 3],
    u_1 in [-1, 1], u_2 in [-3, -2.5], origin (0, 0.5), u_pref = 0 -> (2, 0, -2.5).  Channel 1 fixes u_1 = 0.5;
    channel 0 needs u_0 + u_2 = 0: the projection (1.25, 0.5, -1.25) is outside; the nearest admissible
    (least squares from (2, -2.5) on u_0 + u_2 = 0 within the box) is u_0 = 2.5, u_2 = -2.5 (u_2 on its limit)."""
    B = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    lo, hi = np.array([2.0, -1.0, -3.0]), np.array([3.0, 1.0, -2.5])
    u = reference_command(B, lo, hi, np.array([0.0, 0.5]), np.ones(3), None)
    assert_allclose(u, [2.5, 0.5, -2.5], rtol=0, atol=1e-12)
    assert np.all(u >= lo) and np.all(u <= hi)
    assert np.max(np.abs(B @ u - [0.0, 0.5])) <= 4e-16


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_nearest_feasible_reference_with_two_limits_active_in_turn(sign):
    """B = [1 1 1], limits [0, (1.2, 0.9, 0.1)], origin 2, u_pref = 0: the projection (2/3, 2/3, 2/3) breaks only
    u_2 <= 0.1, but sharing the rest equally would then break u_1 <= 0.9 too.  The nearest admissible command is
    (1, 0.9, 0.1) (KKT: the free u_0 = 1 = lambda/2; u_1 = 0.9 and u_2 = 0.1 both below it, held by their upper
    limits).  The mirror image (limits [(-1.2, -0.9, -0.1), 0], origin -2) gives (-1, -0.9, -0.1)."""
    B = np.array([[1.0, 1.0, 1.0]])
    bound = sign * np.array([1.2, 0.9, 0.1])
    lo, hi = np.minimum(bound, 0.0), np.maximum(bound, 0.0)
    u = reference_command(B, lo, hi, np.array([2.0 * sign]), np.ones(3), None)
    assert_allclose(u, sign * np.array([1.0, 0.9, 0.1]), rtol=0, atol=1e-12)
    assert np.all(u >= lo) and np.all(u <= hi)
    assert abs(float((B @ u)[0]) - 2.0 * sign) <= 4e-16


def test_nearest_feasible_reference_at_a_corner():
    """B = [1 1], limits [0, 0.5]^2, origin 1, u_pref = (1, 0): the projection (1, 0) is outside; the only
    admissible command producing 1 is the corner (0.5, 0.5)."""
    u = reference_command(np.array([[1.0, 1.0]]), np.zeros(2), np.full(2, 0.5), np.array([1.0]), np.ones(2), [1.0, 0.0])
    assert_allclose(u, [0.5, 0.5], rtol=0, atol=1e-12)
    assert np.all(u >= 0.0) and np.all(u <= 0.5)


@pytest.mark.parametrize("name", ["u0", "W0"])
def test_wls_start_option_text_names_the_option(name):
    with pytest.raises(InputError, match=rf"^{name} "):
        allocate(box([-1.0] * 3, [1.0] * 3), [0.1, 0.0, 0.0], method="wls", options={name: ["a", "b", "c"]})


def assert_nearest_admissible(B, lo, hi, origin, w, pref, u, *, tol):
    """KKT certificate of min sum w (u - pref)^2 s.t. B u = origin, lo <= u <= hi (a convex QP): u admissible
    to the last bit, B u = origin, and some multipliers lam (found by an LP, scipy's HiGHS) make
    g = w (u - pref) - B' lam zero on the free effectors, >= 0 at a lower limit and <= 0 at an upper one."""
    from scipy.optimize import linprog

    assert np.all(u >= lo) and np.all(u <= hi), u
    assert np.max(np.abs(B @ u - origin)) <= tol
    grad = w * (u - pref)
    at_lo, at_hi = u <= lo + tol, u >= hi - tol
    free = ~(at_lo | at_hi)
    slack = 1e3 * tol
    rows = [B.T[at_lo & ~at_hi], -B.T[at_hi & ~at_lo], B.T[free], -B.T[free]]
    rhs = [grad[at_lo & ~at_hi] + slack, -grad[at_hi & ~at_lo] + slack, grad[free] + slack, -grad[free] + slack]
    res = linprog(np.zeros(B.shape[0]), A_ub=np.vstack(rows), b_ub=np.concatenate(rhs), bounds=[(None, None)] * B.shape[0])
    assert res.status == 0, res.message


@pytest.mark.parametrize(
    "B,lo,hi,origin,w,pref",
    [
        ([[0, -2, -1, -3, -3], [-3, -2, 2, 1, 3]], [-1, -0.5, 0, -0.5, -0.5], [0.5, 1, 2, 0.5, 1.5], [-0.5, -0.5], [3, 1, 2, 3, 2], [-2, 1, 1, 1.5, -1.5]),
        ([[2, -2, -1, 1], [1, -2, 1, 1]], [0, -0.5, 0, 0], [0.5, 0, 1.5, 1], [1, 0.5], [2, 3, 1, 1], [1, -0.5, 2, -2]),
    ],
)
def test_nearest_feasible_reference_certified_by_kkt(B, lo, hi, origin, w, pref):
    """Weighted, two channels, several limits active at once (cases where a mis-scaled QP followed by the
    clip-and-polish lands elsewhere): the result is admissible and optimal by its KKT certificate."""
    B, lo, hi, origin, w, pref = (np.asarray(x, float) for x in (B, lo, hi, origin, w, pref))
    u = reference_command(B, lo, hi, origin, w, pref)
    assert_nearest_admissible(B, lo, hi, origin, w, pref, u, tol=1e-11)


def test_weights_messages():
    ams = box([-1.0] * 3, [1.0] * 3)
    with pytest.raises(ShapeError, match=r"^weights has length 2; expected 3$"):
        allocate(ams, [0.1, 0.0, 0.0], method="wpinv", options={"weights": [1.0, 2.0]})
    with pytest.raises(InputError, match=r"^weights must be positive; effector 1 has weight -2$"):
        allocate(ams, [0.1, 0.0, 0.0], method="rpi", options={"weights": [1.0, -2.0, 1.0]})


# ---------------------------------------------------------------------------------- group_rows
@pytest.mark.parametrize("m", [3, 60, 62, 63, 70])
def test_group_rows_separates_rows_differing_in_one_effector(m):
    """Rows differing only in effector 0 (the least significant bit of a 60-bit code, lost in float64) are
    different groups; every row lands in the group of its own pattern, at any width."""
    a = np.ones(m, dtype=bool)
    b = a.copy()
    b[0] = False
    c = np.zeros(m, dtype=bool)
    c[m - 1] = True
    mask = np.array([a, b, a, c, b, a])
    groups = group_rows(mask)
    assert len(groups) == 3
    found = {tuple(rows.tolist()): pattern for pattern, rows in groups}
    assert sorted(found) == [(0, 2, 5), (1, 4), (3,)]
    for rows, pattern in found.items():
        assert_array_equal(pattern, mask[rows[0]])
    assert group_rows(np.zeros((0, m), dtype=bool)) == []
    single = group_rows(mask[[0, 2]])
    assert len(single) == 1 and list(single[0][1]) == [0, 1]


def test_frame_bounds_admit_equal_bounds_and_name_crossed_ones():
    """Limits [-1, 1], rate 0.5/s, dt = 0.5 s (a step of 0.25).  u_prev = 1.25 (beyond u_max) gives
    lo = max(-1, 1.0) = 1 = hi = min(1, 1.5): admissible.  u_prev = 2 gives lo = 1.75 > hi = 1: refused, naming
    the first such effector."""
    lo, hi = frame_bounds(-np.ones(3), np.ones(3), [0.0, 1.25, 0.0], [0.5] * 3, 0.5)
    assert_array_equal(lo, [-0.25, 1.0, -0.25])
    assert_array_equal(hi, [0.25, 1.0, 0.25])
    with pytest.raises(BoundsError, match=r"^lower bound exceeds upper bound for effector 1: 1.75 > 1$"):
        frame_bounds(-np.ones(3), np.ones(3), [0.0, 2.0, 3.0], [0.5] * 3, 0.5)


# ------------------------------------------------------------------------------------- direct
def test_direct_lp_origin_inputs_between_the_plus_minus_e1_boundary_points():
    """B = [[1, 0, 1], [0, 1, 1]], box [-1, 1]^3, origin (0.5, 0).  Along +e_1 the boundary is reached at
    lambda = 1.5 by the unique vertex (1, -1, 1); along -e_1 at lambda = 2.5 by (-1, 1, -1).  The origin lies
    between them: u_o = (2.5 (1, -1, 1) + 1.5 (-1, 1, -1)) / 4 = (0.25, -0.25, 0.25)."""
    B = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    ams = AttainableMomentSet(B, -np.ones(3), np.ones(3), origin=[0.5, 0.0])
    res = direct_allocation(ams, [[0.0, 0.0], [3.0, 0.0]], solver="lp:highs")
    assert_allclose(res.u[0], [0.25, -0.25, 0.25], rtol=0, atol=1e-9)
    assert_allclose(res.u[1], [1.0, -1.0, 1.0], rtol=0, atol=1e-9)
    assert res.scale[1] == pytest.approx(0.5, rel=1e-9)


def test_direct_lp_origin_inputs_when_the_scales_sum_to_one():
    """Box [-0.5, 0.5]^2, B = I: +-e_1 reach the boundary at lambda = 0.5 each (sum 1); u_o = 0."""
    ams = box([-0.5, -0.5], [0.5, 0.5])
    res = direct_allocation(ams, [[0.0, 0.0]], solver="lp:highs")
    assert_allclose(res.u, [[0.0, 0.0]], rtol=0, atol=1e-12)


def test_direct_lp_flat_set_with_e1_outside_the_span():
    """Channel 0 is never produced (row of zeros): +-e_1 both have lambda = 0 and the origin's commands are the
    LP's own; they still produce the origin (0, 0.5)."""
    ams = AttainableMomentSet(np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 1.0]]), -np.ones(3), np.ones(3), origin=[0.0, 0.5])
    res = direct_allocation(ams, [[0.0, 0.0]], solver="lp:highs")
    assert np.all(np.isfinite(res.u))
    assert_allclose(res.u @ ams.B.T, [[0.0, 0.5]], rtol=0, atol=1e-12)


class _FailingSolver:
    """An LP solver whose -e_1 solve fails (to reach the origin-allocation error)."""

    def __init__(self, real):
        self.real = real

    def solve(self, d):
        sol = self.real.solve(d)
        if d[0] < 0 and np.count_nonzero(d) == 1:
            return type(sol)(**{**sol.__dict__, "status": "infeasible"}) if hasattr(sol, "__dict__") else sol._replace(status="infeasible")
        return sol


def test_direct_lp_origin_failure_is_reported(monkeypatch):
    real = direct_module.lp.make_lp_solver
    monkeypatch.setattr(direct_module.lp, "make_lp_solver", lambda method, ams, warm_start=True: _FailingSolver(real(method, ams, warm_start=warm_start)))
    with pytest.raises(InputError, match=r"^method 'lp:highs' could not allocate the origin \(optimal, infeasible\)$"):
        direct_allocation(box([-1.0] * 2, [1.0] * 2), [[0.5, 0.0]], solver="lp:highs")


def test_direct_geometric_origin_inputs_of_rank_one_and_rank_zero_sets():
    """Rank 1: B = [[1, 2, 0.5], [2, 4, 1]], origin (0.5, 1): zero demand produces the origin.
    Rank 0 (B = 0): zero demand gives the middle of the box, any other demand scale 0."""
    ams = AttainableMomentSet(np.array([[1.0, 2.0, 0.5], [2.0, 4.0, 1.0]]), -np.ones(3), np.ones(3), origin=[0.5, 1.0])
    res = direct_allocation(ams, [[0.0, 0.0]])
    assert_allclose(res.u @ ams.B.T, [[0.5, 1.0]], rtol=0, atol=1e-14)
    zero = AttainableMomentSet(np.zeros((2, 3)), -np.ones(3), np.array([1.0, 3.0, 1.0]))
    res = direct_allocation(zero, [[0.0, 0.0], [1.0, 0.0]])
    assert_array_equal(res.u, [[0.0, 1.0, 0.0]] * 2)
    assert_array_equal(res.scale, [np.inf, 0.0])


@pytest.mark.parametrize("method", ["hrep", "lp:highs"])
def test_direct_zero_and_tiny_demands_without_warnings(method):
    """Cube: a zero demand gives scale inf and u = 0; 1e-320 (subnormal) has lambda = 1/1e-320, beyond float64:
    inf, and u = 0 + (u_b - 0)/inf = 0.  No RuntimeWarning on the way; residual per demand, shape (n,)."""
    ams = box([-1.0] * 3, [1.0] * 3)
    ctx = strict()
    try:
        res = direct_allocation(ams, [[0.0, 0.0, 0.0], [1e-320, 0.0, 0.0], [2.0, 0.0, 0.0]], solver=method)
    finally:
        ctx.__exit__(None, None, None)
    assert_array_equal(res.scale[:2], [np.inf, np.inf])
    assert res.scale[2] == pytest.approx(0.5, rel=1e-12)
    assert_allclose(res.u, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], rtol=0, atol=1e-12)
    assert res.residual.shape == (3,)
    assert list(res.outcome) == ["optimal", "optimal", "scaled"]


def test_direct_allocation_in_blocks_equals_one_block(monkeypatch):
    """Demands split into blocks of ALLOCATION_CHUNK give the same result as one call; exactly one block's worth
    is not split."""
    ams = box([-1.0, -2.0, -1.0], [3.0, 2.0, 1.0])
    d = np.array([[8.0, 1.0, 0.0], [0.5, 0.5, 0.5], [0.0, 0.0, 0.0], [-4.0, 4.0, 1.0], [0.1, -0.2, 0.3], [1.0, 1.0, 1.0], [-1.0, 0.0, 0.0]])
    whole = direct_allocation(ams, d)
    whole_lp = direct_allocation(ams, d, solver="lp:highs")
    monkeypatch.setattr(direct_module, "ALLOCATION_CHUNK", 3)
    for rows in (slice(None), slice(0, 3)):
        parts = direct_allocation(ams, d[rows])
        parts_lp = direct_allocation(ams, d[rows], solver="lp:highs")
        for field in ("u", "scale", "achieved", "status", "residual"):
            assert_array_equal(getattr(parts, field), getattr(whole, field)[rows], err_msg=field)
            assert_array_equal(getattr(parts_lp, field), getattr(whole_lp, field)[rows], err_msg=field)
    assert_allclose(whole.u[0], [3.0, 3.0 / 8.0, 0.0], rtol=1e-15)  # lambda = 3/8 along (8, 1, 0)


def test_direct_allocation_names_the_wrong_set_type():
    with pytest.raises(InputError, match=r"^ams must be an AttainableMomentSet; got str$"):
        direct_allocation("set", [1.0, 0.0])


# --------------------------------------------------------------------------------------- ACAI
def test_acai_messages():
    with pytest.raises(InputError, match=r"^ams must be an AttainableMomentSet; got list$"):
        acai([1.0])
    with pytest.raises(ShapeError, match=r"^point has length 2; expected 3$"):
        acai(box([-1.0] * 3, [1.0] * 3), point=[0.0, 0.0])


def test_acai_just_outside_a_vertex_counts_within_the_tolerance():
    """Cube [-1, 1]^3 (size 3): the point (1 + 1e-9)(1, 1, 1) is 1e-9 beyond three facets, within
    ORIGIN_TOL * size = 3e-9, so the index is the slack -1e-9 (not minus the distance sqrt3 1e-9).
    1e-8 beyond is outside: minus the distance, -sqrt3 1e-8."""
    ams = box([-1.0] * 3, [1.0] * 3)
    assert acai(ams, point=[1.0 + 1e-9] * 3) == pytest.approx(-1e-9, rel=1e-6)
    assert acai(ams, point=[1.0 + 1e-8] * 3) == pytest.approx(-np.sqrt(3.0) * 1e-8, rel=1e-6)
    assert acai(ams, point=[0.5, 0.0, 0.0]) == pytest.approx(0.5, rel=1e-15)


def test_acai_du_on_a_facet_is_plus_zero():
    """Du's index at a point on a face of the cube: s = 1 - |1| = 0 for that pair, min s = 0: +0.0."""
    value = acai(box([-1.0] * 3, [1.0] * 3), point=[1.0, 0.0, 0.0], convention="du")
    assert value == 0.0 and not np.signbit(value)


def test_acai_flat_set_with_a_fixed_effector():
    """Rows 0 and 2 equal, effector 2 fixed at 0.5 (a zero range): the set is {(u_0 + 1, u_1, u_0 + 1)},
    u_0, u_1 in [-1, 1], i.e. x_0 = x_2 in [0, 2], |x_1| <= 1.  (3, 0, 3) is sqrt2 from (2, 0, 2); (3, 0, 4) is
    sqrt5 from (2, 0, 2)... by least squares: x_0 = x_2 = t, min (3 - t)^2 + (4 - t)^2 at t = 3.5 -> 2: sqrt(1 + 4).
    A point of the set (1, 0.5, 1) has index +0.0; one 1e-9 outside it (within ORIGIN_TOL * size = 2.4e-9) too."""
    ams = AttainableMomentSet(np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 0.0], [1.0, 0.0, 2.0]]), np.array([-1.0, -1.0, 0.5]),
                              np.array([1.0, 1.0, 0.5]), origin=[1.0, 0.0, 1.0])
    assert ams.is_flat
    assert acai(ams, point=[3.0, 0.0, 3.0]) == pytest.approx(-SQRT2, rel=1e-12)
    assert acai(ams, point=[3.0, 0.0, 4.0]) == pytest.approx(-np.sqrt(5.0), rel=1e-12)
    assert distance_to_set(ams, [3, 0, 4]) == pytest.approx(np.sqrt(5.0), rel=1e-12)
    for p in ([1.0, 0.5, 1.0], [1.0, 1.0 + 1e-9, 1.0]):
        value = acai(ams, point=p)
        assert value == 0.0 and not np.signbit(value), (p, value)


def test_acai_every_effector_fixed():
    """Both ranges zero: the set is the single point (0.5, -0.25) (size 0): index +0.0 there, -1 one unit away."""
    ams = AttainableMomentSet(np.eye(2), np.array([0.5, -0.25]), np.array([0.5, -0.25]), origin=[0.5, -0.25])
    value = acai(ams)
    assert value == 0.0 and not np.signbit(value)
    assert acai(ams, point=[1.5, -0.25]) == -1.0
    assert distance_to_set(ams, [0.5, 1.75]) == 2.0
