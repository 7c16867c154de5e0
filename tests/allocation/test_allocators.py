"""The classic allocators: known answers, QP cross-checks, properties, coverage, rate limits.

Tolerances are stated per test; ``size`` is ``ams.size`` (sum of generator lengths).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import assert_message, random_set
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal
from qp_reference import clarabel_wls

from alloc import AttainableMomentSet, boundary_scale, uniform_directions
from alloc.allocation import ALLOCATOR_METHODS as METHODS
from alloc.allocation import (
    CgiOptions,
    DaisyOptions,
    PinvOptions,
    RpiOptions,
    WlsOptions,
    WpinvOptions,
    allocate,
    coverage,
    frame_bounds,
    rate_limited_ams,
    reach_scale,
    simulate,
)
from alloc.allocation.allocate import Prepared
from alloc.errors import BoundsError, FlatSetError, InputError, ShapeError, UnknownMethodError

ALL_METHODS = ("pinv", "wpinv", "rpi", "cgi", "rpi-best", "cgi-best", "daisy", "wls", "ip", "fxp", "sls", "mls", "dynamic", "px4", "direct")
#: The methods that meet the zero demand exactly: all but fxp, whose 100 fixed-point iterations (QCAT's imax) from
#: the middle of the box approach u_o without reaching it (tests/allocation/test_fxp.py checks it converges).
EXACT_AT_ZERO = tuple(m for m in ALL_METHODS if m != "fxp")


def options_for(method: str, m: int) -> object:
    """Options that make every method runnable on a set with m effectors."""
    if method == "wpinv":
        return WpinvOptions(weights=np.linspace(1.0, 3.0, m))
    if method == "daisy":
        return DaisyOptions(groups=[list(range(0, m // 2)), list(range(m // 2, m))])
    return None


def cube(k: int = 3) -> AttainableMomentSet:
    """B = I, limits +-1, origin 0: the AMS is the cube [-1, 1]^k."""
    return AttainableMomentSet(np.eye(k), -np.ones(k), np.ones(k))


# --------------------------------------------------------------------------- known answers
def test_identity_pinv_clip_and_scale():
    """B = I: clip clips each component; scale divides by the largest |d_i| (here 3)."""
    ams = cube()
    d = np.array([[2.0, 0.5, -3.0], [0.2, -0.4, 0.9]])
    clip = allocate(ams, d, method="pinv")
    assert_allclose(clip.u, [[1.0, 0.5, -1.0], [0.2, -0.4, 0.9]], rtol=0, atol=1e-15)
    scale = allocate(ams, d, method="pinv", options=PinvOptions(saturation="scale"))
    assert_allclose(scale.u, [d[0] / 3.0, d[1]], rtol=0, atol=1e-15)
    assert_allclose(scale.achieved, scale.u, atol=1e-15)
    assert list(clip.status) == ["unmet", "met"]
    assert list(clip.active) == [2, 0]


def test_identity_wls_closed_form():
    """B = I, W_u = W_v = I, u_d = 0: the unconstrained optimum is u = gamma d / (1 + gamma)."""
    ams = cube()
    d = np.array([[0.5, 0.2, -0.1], [-0.9, 0.0, 0.3]])
    for gamma in (1.0, 10.0, 1e6):
        res = allocate(ams, d, method="wls", options=WlsOptions(gamma=gamma))
        assert_allclose(res.u, gamma * d / (1.0 + gamma), rtol=1e-14, atol=1e-16, err_msg=f"gamma={gamma}")
        assert np.all(res.iterations == 1) and np.all(res.active == 0)


def test_identity_wls_saturated_closed_form():
    """B = I, demand beyond a limit: that effector sits at its bound, the others as unconstrained."""
    ams = cube()
    gamma = 1e6
    res = allocate(ams, [3.0, 0.5, -0.25], method="wls", options=WlsOptions(gamma=gamma))
    expected = np.array([1.0, 0.5, -0.25]) * np.array([1.0, gamma / (1 + gamma), gamma / (1 + gamma)])
    assert_allclose(res.u[0], expected, rtol=1e-14)
    assert res.active[0] == 1


def test_identity_direct_and_redistribution():
    """B = I: direct allocation scales to the cube's face; rpi/cgi cannot help (equal to clipping)."""
    ams = cube()
    d = np.array([[2.0, 0.5, -3.0]])
    assert_allclose(allocate(ams, d, method="direct").u, d / 3.0, atol=1e-15)
    for method in ("rpi", "cgi"):
        assert_allclose(allocate(ams, d, method=method).u, [[1.0, 0.5, -1.0]], atol=1e-15, err_msg=method)


def test_wpinv_known_answer():
    """min d1^2 + 4 d2^2 s.t. d1 + d2 = 1 gives (0.8, 0.2); the third effector alone makes the second channel."""
    B = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    ams = AttainableMomentSet(B, -np.ones(3), np.ones(3))
    res = allocate(ams, [1.0, 0.5], method="wpinv", options={"weights": [1.0, 4.0, 1.0]})
    assert_allclose(res.u[0], [0.8, 0.2, 0.5], rtol=1e-14)


def test_two_dimensional_pinv_coverage_is_three_quarters():
    """B = [[1,0,1],[0,1,1]], limits +-1: AMS area 12, pinv region area 9 (by hand), ratio 0.75."""
    B = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    ams = AttainableMomentSet(B, -np.ones(3), np.ones(3))
    assert_allclose(ams.volume, 12.0, rtol=1e-14)
    res = coverage(ams, "pinv")
    assert res.exact and res.how == "linear-region"
    assert_allclose(res.ratio, 0.75, rtol=1e-12)
    assert_allclose(coverage(cube(), "pinv").ratio, 1.0, rtol=1e-12)


def test_unsaturated_demands_met_exactly_by_pinv():
    """Demands whose pinv command is within limits are produced to rounding (1e-12 * size)."""
    ams = random_set(3, 8, seed=5)
    prep = Prepared(ams, "pinv", None)
    d = uniform_directions(2000, 3, seed=3) * np.random.default_rng(4).uniform(0, 0.5 * ams.size, 2000)[:, None] / 10
    P = np.linalg.pinv(ams.B)
    u_lin = prep.u_ref + d @ P.T
    inside = np.all((u_lin >= ams.u_min) & (u_lin <= ams.u_max), axis=1)
    assert 100 < np.count_nonzero(inside) < 2000
    res = allocate(ams, d[inside], method="pinv")
    assert np.max(res.error) <= 1e-12 * ams.size
    assert_allclose(res.u, u_lin[inside], rtol=0, atol=1e-12 * np.max(np.abs(u_lin)))
    assert np.all(res.status == "met")


@pytest.mark.parametrize("method", EXACT_AT_ZERO)
def test_zero_demand_gives_origin_with_rotor_limits(method):
    """Rotors u = omega^2 in [omega_min^2, omega_max^2] (asymmetric, nonzero), hover origin: demand 0 makes the origin.

    For the pseudo-inverse family and wls the command is exactly the reference u_o
    (u_o = u_pref + P (origin - B u_pref), u_pref = clip(0) = u_min), to 1e-12.
    """
    rng = np.random.default_rng(11)
    m = 8
    B = np.vstack([np.full(m, 0.3), rng.uniform(-10, 10, m), rng.uniform(-1, 1, m)])
    u_min = np.full(m, 0.04)  # (0.2 omega_max)^2
    u_max = np.ones(m)
    hover = np.array([1.0, 0.0, 0.0])
    ams = AttainableMomentSet(B, u_min, u_max, origin=hover)
    prep = Prepared(ams, method, options_for(method, m))
    res = allocate(ams, np.zeros((2, 3)), method=method, options=options_for(method, m))
    assert np.max(res.error) <= 1e-12 * ams.size
    if method != "direct":
        u_o = prep.problem.u_ref
        assert_allclose(B @ u_o, hover, atol=1e-13)
        assert_allclose(res.u, np.tile(u_o, (2, 1)), atol=1e-12)


# --------------------------------------------------------------------------- properties
set_params = st.tuples(st.integers(2, 4), st.integers(0, 4), st.integers(0, 10_000))


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(set_params)
def test_limits_never_violated_and_redistribution_never_worse(params):
    """For random B, asymmetric limits and an interior origin: every method keeps u within its limits,
    and rpi-best/cgi-best are never worse than pinv-clip (their first iterate) nor than rpi/cgi (their last),
    demand by demand."""
    k, extra, seed = params
    m = k + 1 + extra
    ams = random_set(k, m, seed)
    d = uniform_directions(64, k, seed=seed) * (boundary_scale(ams, uniform_directions(64, k, seed=seed))
                                                  * np.linspace(0.1, 2.5, 64))[:, None]
    errors = {}
    for method in ALL_METHODS:
        res = allocate(ams, d, method=method, options=options_for(method, m))
        assert np.all(res.u >= ams.u_min) and np.all(res.u <= ams.u_max), method
        assert_allclose(res.achieved, res.u @ ams.B.T - ams.origin, atol=1e-12 * ams.size)
        errors[method] = res.error
    slack = 1e-12 * ams.size
    for method in ("rpi", "cgi"):
        assert np.all(errors[f"{method}-best"] <= errors["pinv"] + slack), method
        assert np.all(errors[f"{method}-best"] <= errors[method] + slack), method


@settings(max_examples=25, deadline=None, derandomize=True)
@given(set_params, st.booleans())
def test_rpi_equals_cgi(params, weighted):
    """With the same weights and u_d = u_o the two redistribution schemes take the same iterates:
    the free part of every pseudo-inverse step lies in the W-orthogonal complement of null(B_F)."""
    k, extra, seed = params
    m = k + 1 + extra
    ams = random_set(k, m, seed)
    w = np.random.default_rng(seed).uniform(0.5, 3.0, m) if weighted else None
    d = uniform_directions(50, k, seed=seed + 1) * (2 * ams.size / m)
    a = allocate(ams, d, method="rpi", options=RpiOptions(weights=w)).u
    b = allocate(ams, d, method="cgi", options=CgiOptions(weights=w)).u
    assert_allclose(a, b, rtol=0, atol=1e-10 * np.max(ams.u_max - ams.u_min))


# --------------------------------------------------------------------------- WLS against Clarabel
def kkt_violation(A: np.ndarray, b: np.ndarray, u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Largest violation of the box-QP optimality conditions, relative to |A'b| + |A'A| |u|."""
    g = 2 * A.T @ (A @ u - b)
    at_lo, at_hi = u <= lo, u >= hi
    free = ~(at_lo | at_hi)
    bad = np.concatenate([np.abs(g[free]), np.maximum(-g[at_lo], 0), np.maximum(g[at_hi], 0)])
    scale = np.linalg.norm(A.T @ b) + np.linalg.norm(A.T @ A, 2) * np.linalg.norm(u) + 1e-300
    return float(np.max(bad, initial=0.0) / scale)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("gamma", [1e2, 1e6])
def test_wls_matches_clarabel(seed, gamma):
    """Active-set WLS = the same QP by Clarabel, to 1e-9 in u (absolute, u ranges ~1), demands 0.3-1.8 x lambda."""
    k, m = 3, 7
    ams = random_set(k, m, seed)
    d = uniform_directions(16, k, seed=seed)
    demands = d * (boundary_scale(ams, d) * np.linspace(0.3, 1.8, 16))[:, None]
    Wu = np.diag(np.random.default_rng(seed).uniform(0.5, 2.0, m))
    opts = WlsOptions(gamma=gamma, Wu=Wu, Wv=[1.0, 2.0, 0.5])
    res = allocate(ams, demands, method="wls", options=opts)
    setup = Prepared(ams, "wls", opts).wls
    for i in range(demands.shape[0]):
        b = setup.rhs(ams.origin + demands[i : i + 1])[0]
        ref = clarabel_wls(setup.A, b, ams.u_min, ams.u_max)
        assert_allclose(res.u[i], ref, rtol=0, atol=1e-9, err_msg=f"demand {i}")
        assert kkt_violation(setup.A, b, res.u[i], ams.u_min, ams.u_max) <= 1e-12
    assert np.all(res.status != "max_iter")


def test_wls_warm_start_and_iteration_limit():
    """Starting from the optimal working set takes one iteration and gives the same u; max_iter=1 stops early."""
    ams = random_set(3, 7, seed=2)
    d = uniform_directions(40, 3, seed=9) * (1.5 * boundary_scale(ams, uniform_directions(40, 3, seed=9)))[:, None]
    cold = allocate(ams, d, method="wls")
    prep = Prepared(ams, "wls", None)
    out = prep.solve(d)
    warm = allocate(ams, d, method="wls", options=WlsOptions(u0=cold.u, W0=out.working_set))
    assert_allclose(warm.u, cold.u, rtol=0, atol=1e-12)
    assert np.all(warm.iterations == 1)
    assert np.any(cold.iterations > 1)
    short = allocate(ams, d, method="wls", options=WlsOptions(max_iter=1))
    assert np.any(short.status == "max_iter")
    assert np.all(short.u >= ams.u_min) and np.all(short.u <= ams.u_max)


# --------------------------------------------------------------------------- daisy chaining
def test_daisy_priority_order():
    """Group 2 stays at u_o while group 1 meets the demand; when group 1 saturates, group 2 takes the rest."""
    B = np.array([[1.0, 0.0, 0.5, 0.0], [0.0, 1.0, 0.0, 0.5]])
    ams = AttainableMomentSet(B, -np.ones(4), np.ones(4))
    opts = DaisyOptions(groups=[[0, 1], [2, 3]])
    small = allocate(ams, [0.4, -0.7], method="daisy", options=opts)
    assert_allclose(small.u[0], [0.4, -0.7, 0.0, 0.0], atol=1e-15)
    big = allocate(ams, [1.3, -1.2], method="daisy", options=opts)
    assert_allclose(big.u[0], [1.0, -1.0, 0.6, -0.4], atol=1e-14)
    reverse = allocate(ams, [0.4, -0.2], method="daisy", options=DaisyOptions(groups=[[2, 3], [0, 1]]))
    assert_allclose(reverse.u[0], [0.0, 0.0, 0.8, -0.4], atol=1e-15)
    assert np.all(big.iterations == 2) and big.status[0] == "met"


# --------------------------------------------------------------------------- validation
def test_unknown_options_named():
    ams = cube()
    with pytest.raises(InputError, match=r"unknown option\(s\) 'weights' for method 'pinv'; allowed: saturation, u_pref"):
        allocate(ams, [0.1, 0, 0], method="pinv", options={"weights": [1, 1, 1]})
    with pytest.raises(InputError, match="must be PinvOptions"):
        allocate(ams, [0.1, 0, 0], method="pinv", options=WlsOptions())
    known = "pinv, wpinv, rpi, cgi, rpi-best, cgi-best, daisy, wls, ip, fxp, sls, mls, dynamic, px4, direct"
    with pytest.raises(UnknownMethodError, match=f"expected one of: {known}$"):
        allocate(ams, [0.1, 0, 0], method="ganged")
    with pytest.raises(InputError, match="needs options.weights"):
        allocate(ams, [0.1, 0, 0], method="wpinv")
    with pytest.raises(InputError, match="weights must be positive; effector 1"):
        allocate(ams, [0.1, 0, 0], method="wpinv", options={"weights": [1, 0, 1]})
    with pytest.raises(InputError, match="saturation must be one of clip, scale"):
        allocate(ams, [0.1, 0, 0], method="pinv", options={"saturation": "rescale"})
    with pytest.raises(InputError, match="effector 1 appears twice"):
        allocate(ams, [0.1, 0, 0], method="daisy", options={"groups": [[0, 1], [1, 2]]})
    with pytest.raises(InputError, match="needs options.groups"):
        allocate(ams, [0.1, 0, 0], method="daisy")
    with pytest.raises(ShapeError, match=r"Wu has shape \(2, 2\); expected \(3, 3\)"):
        allocate(ams, [0.1, 0, 0], method="wls", options={"Wu": np.eye(2)})
    with pytest.raises(InputError, match="gamma must be positive"):
        allocate(ams, [0.1, 0, 0], method="wls", options={"gamma": 0.0})
    with pytest.raises(ShapeError, match=r"demands must have shape \(n, 3\)"):
        allocate(ams, [0.1, 0], method="pinv")
    assert set(METHODS) == set(ALL_METHODS)


def test_result_serialises(tmp_path):
    ams = random_set(3, 6, seed=1)
    res = allocate(ams, uniform_directions(5, 3, seed=2), method="wls")
    text = json.dumps(res.to_dict())
    assert json.loads(text)["n"] == 5
    res.to_npz(tmp_path / "r.npz")
    with np.load(tmp_path / "r.npz") as z:
        assert_allclose(z["u"], res.u, rtol=0, atol=0)
        assert list(z["status"]) == list(res.status)


# --------------------------------------------------------------------------- coverage
@pytest.mark.parametrize("seed", [3, 8])
def test_coverage_exact_agrees_with_rays(seed):
    """pinv: exact linear-region volume and the ray estimate (4000 directions) agree within 4 SE."""
    ams = random_set(3, 7, seed)
    exact = coverage(ams, "pinv")
    rays = coverage(ams, "pinv", mode="rays", n_directions=4000, seed=seed)
    assert exact.exact and not rays.exact and rays.standard_error > 0
    assert abs(exact.ratio - rays.ratio) <= 4 * rays.standard_error, (exact.ratio, rays.ratio, rays.standard_error)


def test_direct_coverage_is_one():
    """Direct allocation reaches the whole AMS: 1 by construction, and 1 exactly by the ray ratio estimator."""
    ams = random_set(3, 7, seed=4)
    assert coverage(ams, "direct").ratio == 1.0 and coverage(ams, "direct").exact
    rays = coverage(ams, "direct", mode="rays", n_directions=300)
    assert_allclose(rays.ratio, 1.0, rtol=1e-12)
    rho, lam = reach_scale(ams, uniform_directions(50, 3, seed=1), "direct")
    assert_allclose(rho, lam, rtol=0, atol=0)


def test_coverage_ordering_and_errors():
    """pinv <= rpi-best <= 1 on random sets (the ray estimates over the same directions); flat sets and
    mode='exact' for iterative methods are errors."""
    ams = random_set(3, 7, seed=6)
    pinv = coverage(ams, "pinv", mode="rays", n_directions=600, seed=1)
    rpi = coverage(ams, "rpi-best", mode="rays", n_directions=600, seed=1)
    assert pinv.ratio <= rpi.ratio <= 1.0
    assert coverage(ams, "rpi", n_directions=30, seed=1).how == "points"  # not known to be star-shaped
    with pytest.raises(InputError, match="no closed-form coverage"):
        coverage(ams, "wls", mode="exact")
    flat = AttainableMomentSet(np.array([[1.0, 2.0], [2.0, 4.0]]), -np.ones(2), np.ones(2))
    with pytest.raises(FlatSetError, match="flat"):
        coverage(flat, "pinv")


# --------------------------------------------------------------------------- rate limits
def test_frame_bounds_known_answer():
    lo, hi = frame_bounds(np.array([-1.0, 0.0]), np.array([1.0, 1.0]), np.array([0.9, 0.05]), [2.0, 1.0], 0.1)
    assert_allclose(lo, [0.7, 0.0], atol=1e-15)
    assert_allclose(hi, [1.0, 0.15], atol=1e-15)
    lo, hi = frame_bounds(np.array([-1.0, 0.0]), np.array([1.0, 1.0]), np.array([0.0, 0.5]), [[-1.0, 2.0], [-0.5, 0.0]], 0.1)
    assert_allclose(lo, [-0.1, 0.45], atol=1e-15)
    assert_allclose(hi, [0.2, 0.5], atol=1e-15)
    with pytest.raises(InputError, match="rate_limits must be non-negative; effector 0"):
        frame_bounds(np.zeros(2), np.ones(2), np.zeros(2), [-1.0, 1.0], 0.1)


def test_frame_bounds_admit_equal_bounds_and_name_crossed_ones():
    """Limits [-1, 1], rate 0.5/s, dt = 0.5 s (a step of 0.25).  u_prev = 1.25 (beyond u_max) gives
    lo = max(-1, 1.0) = 1 = hi = min(1, 1.5): admissible.  u_prev = 2 gives lo = 1.75 > hi = 1: refused, naming
    the first such effector."""
    lo, hi = frame_bounds(-np.ones(3), np.ones(3), [0.0, 1.25, 0.0], [0.5] * 3, 0.5)
    assert_array_equal(lo, [-0.25, 1.0, -0.25])
    assert_array_equal(hi, [0.25, 1.0, 0.25])
    with pytest.raises(BoundsError) as info:
        frame_bounds(-np.ones(3), np.ones(3), [0.0, 2.0, 3.0], [0.5] * 3, 0.5)
    assert_message(info, "lower bound", "upper bound", "effector 1", "1.75 > 1")


def test_rate_limited_ams():
    ams = random_set(3, 6, seed=3)
    u_prev = (ams.u_min + ams.u_max) / 2
    r = np.full(6, 0.5)
    frame = rate_limited_ams(ams, u_prev, r, 0.2)
    assert_allclose(frame.u_min, np.maximum(ams.u_min, u_prev - 0.1), atol=1e-15)
    assert_allclose(frame.u_max, np.minimum(ams.u_max, u_prev + 0.1), atol=1e-15)
    assert_allclose(frame.origin, ams.B @ u_prev, atol=1e-15)
    assert frame.volume < ams.volume


@pytest.mark.parametrize("method", ALL_METHODS)
def test_simulate_respects_rate_and_position_limits(method):
    """Every frame: u within [u_min, u_max] and |u_t - u_(t-1)| <= r dt (to 1e-12); u equals the bounds it reports."""
    ams = random_set(3, 6, seed=7)
    t = np.linspace(0, 2, 60)
    lam = boundary_scale(ams, np.eye(3))
    demands = np.stack([0.9 * lam[0] * np.sin(3 * t), 0.5 * lam[1] * np.cos(2 * t), 0.7 * lam[2] * np.sign(np.sin(5 * t))], axis=1)
    rates = np.full(6, 2.0)
    dt = 0.02
    sim = simulate(ams, demands, method=method, options=options_for(method, 6), rate_limits=rates, dt=dt)
    assert np.all(sim.u >= ams.u_min) and np.all(sim.u <= ams.u_max)
    assert np.all(sim.u >= sim.lower) and np.all(sim.u <= sim.upper)
    assert np.max(np.abs(np.diff(sim.u, axis=0))) <= 2.0 * dt + 1e-12
    assert_allclose(sim.achieved, sim.u @ ams.B.T - ams.origin, atol=1e-12 * ams.size)
    assert sim.t.shape == (60,) and sim.status.shape == (60,)


def test_simulate_without_binding_rates_equals_batch_and_hot_start():
    """Rates too fast to bind: the sequence equals the batch allocation; WLS hot start gives the same u in fewer iterations."""
    ams = random_set(3, 6, seed=8)
    t = np.linspace(0, 1, 40)
    demands = 0.3 * ams.size / 6 * np.stack([np.sin(2 * t), np.cos(3 * t), np.sin(t)], axis=1)
    for method in ("pinv", "rpi", "wls", "direct"):
        sim = simulate(ams, demands, method=method, rate_limits=np.full(6, 1e9), dt=0.01)
        batch = allocate(ams, demands, method=method)
        assert_allclose(sim.u, batch.u, rtol=0, atol=1e-11, err_msg=method)
    hot = simulate(ams, demands, method="wls", rate_limits=np.full(6, 1e9), dt=0.01)
    cold = simulate(ams, demands, method="wls", rate_limits=np.full(6, 1e9), dt=0.01, hot_start=False)
    assert_allclose(hot.u, cold.u, rtol=0, atol=1e-11)
    assert hot.iterations.sum() <= cold.iterations.sum()


def test_direct_solver_name_checked():
    with pytest.raises(UnknownMethodError, match="unknown direct-allocation solver 'simplex'"):
        allocate(cube(), [0.1, 0, 0], method="direct", options={"solver": "simplex"})


def test_public_functions_document_their_parameters():
    """Every parameter of every public function of alloc.allocation (and its figure and command) is named in its docstring."""
    import inspect

    import alloc.allocation as pkg
    from alloc import plots
    from alloc.cli import compare as command

    functions = [getattr(pkg, name) for name in pkg.__all__ if inspect.isfunction(getattr(pkg, name))]
    functions += [plots.plot_compare, command.add_parser, command.run]
    for fn in functions:
        doc = inspect.getdoc(fn) or ""
        assert doc, fn.__name__
        for param in inspect.signature(fn).parameters:
            assert param in doc, f"{fn.__name__}: parameter {param!r} is not documented"


def test_named_degenerate_sets(degenerate_set):
    """Parallel, coplanar, zero and near-parallel columns: limits hold, zero demand met, rpi-best <= pinv-clip,
    WLS optimal (KKT to 1e-12), direct meets attainable demands (1e-9 size)."""
    name, ams = degenerate_set
    m = ams.m
    d = uniform_directions(40, ams.k, seed=2)
    d = d * (boundary_scale(ams, d) * np.linspace(0.2, 1.6, 40))[:, None]
    results = {}
    for method in ALL_METHODS:
        res = allocate(ams, np.vstack([np.zeros(ams.k), d]), method=method, options=options_for(method, m))
        assert np.all(res.u >= ams.u_min) and np.all(res.u <= ams.u_max), (name, method)
        assert method not in EXACT_AT_ZERO or res.error[0] <= 1e-9 * ams.size, (name, method, res.error[0])
        results[method] = res
    assert np.all(results["rpi-best"].error <= results["pinv"].error + 1e-12 * ams.size), name
    attainable = np.linspace(0.2, 1.6, 40) <= 1.0
    assert np.max(results["direct"].error[1:][attainable]) <= 1e-9 * ams.size, name
    setup = Prepared(ams, "wls", None).wls
    for i in range(1, 41, 7):
        b = setup.rhs(ams.origin + d[i - 1 : i])[0]
        assert kkt_violation(setup.A, b, results["wls"].u[i], ams.u_min, ams.u_max) <= 1e-12, (name, i)


def test_simulation_result_serialises(tmp_path):
    ams = random_set(3, 6, seed=2)
    sim = simulate(ams, np.zeros((4, 3)), method="wls", rate_limits=np.ones(6), dt=0.01)
    assert json.loads(json.dumps(sim.to_dict()))["method"] == "wls"
    sim.to_npz(tmp_path / "s.npz")
    with np.load(tmp_path / "s.npz") as z:
        assert_allclose(z["u"], sim.u, rtol=0, atol=0)
