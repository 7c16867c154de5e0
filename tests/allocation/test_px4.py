"""``"px4"``: PX4's prioritised sequential desaturation, against a plain per-demand reference written from the
algorithm of docs/allocators.md, and by its properties (limits, which axis is given up first).

Tolerances: the reference does the same arithmetic in another order (scalar loops), so commands agree to
1e-12 of the effectors' range; "a channel kept" means its moment error is below 1e-9 of the set's size.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet
from alloc.allocation import allocate
from alloc.errors import InputError
from alloc.runtime.files import load_set

FLT_EPS = float(np.finfo(np.float32).eps)


# ----------------------------------------------------------------------------- the reference, one demand at a time
def gain(u, w, lo, hi):
    k_min = k_max = 0.0
    big = max(abs(x) for x in w)
    for ui, wi, li, hi_i in zip(u, w, lo, hi):
        if big == 0.0 or abs(wi) < FLT_EPS * big:
            continue
        for beyond, limit in ((ui < li, li), (ui > hi_i, hi_i)):
            if beyond:
                k = (limit - ui) / wi
                k_min, k_max = min(k_min, k), max(k_max, k)
    return k_min + k_max


def desat(u, w, lo, hi, increase_only=False):
    g = gain(u, w, lo, hi)
    if increase_only and g < 0.0:
        return u
    u = [ui + g * wi for ui, wi in zip(u, w)]
    g = 0.5 * gain(u, w, lo, hi)
    return [ui + g * wi for ui, wi in zip(u, w)]


def reference(B, lo, hi, u_trim, d, thrust=0, yaw=None, airmode="disabled", margin=0.15):
    """PX4's steps for one demand d (relative to the origin), in scalar loops."""
    k, m = B.shape
    yaw = k - 1 if yaw is None else yaw
    P = np.linalg.pinv(B)
    col = {c: [float(P[i, c]) for i in range(m)] for c in range(k)}
    down = [-x for x in col[thrust]]
    lo, hi = [float(x) for x in lo], [float(x) for x in hi]

    def mix(channels):
        return [float(u_trim[i]) + sum(col[c][i] * float(d[c]) for c in channels) for i in range(m)]

    if airmode == "rpy":
        u = desat(mix(range(k)), down, lo, hi)
        u = desat(u, col[yaw], lo, hi)
    else:
        u = mix([c for c in range(k) if c != yaw])
        if airmode == "disabled":
            u = desat(u, down, lo, hi, increase_only=True)
            for c in range(k):
                if c not in (thrust, yaw):
                    u = desat(u, col[c], lo, hi)
        else:
            u = desat(u, down, lo, hi)
        u = [ui + col[yaw][i] * float(d[yaw]) for i, ui in enumerate(u)]
        raised = [h + margin * (h - low) for low, h in zip(lo, hi)]
        u = desat(u, col[yaw], lo, raised)
        u = desat(u, down, lo, hi, increase_only=True)
    return np.clip(np.array(u), lo, hi)


# ----------------------------------------------------------------------------- sets
def hexarotor(seed: int) -> AttainableMomentSet:
    """A random hexarotor: channels (n_z, p_dot, q_dot, r_dot), u in [0, 1], origin at the equal-thrust hover."""
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, 6))
    arm = rng.uniform(0.8, 1.2, 6)
    thrust = rng.uniform(0.2, 0.3, 6)
    spin = np.array([1, -1, 1, -1, 1, -1]) * rng.uniform(0.04, 0.06, 6)
    B = np.vstack([thrust, thrust * arm * np.sin(angles) * 10, -thrust * arm * np.cos(angles) * 10, spin * 10])
    hover = B @ np.full(6, 0.55)
    return AttainableMomentSet(B, np.zeros(6), np.ones(6), origin=hover)


def demands(ams: AttainableMomentSet, n: int, seed: int) -> np.ndarray:
    """Demands from small to well outside the AMS, every channel excited."""
    rng = np.random.default_rng(seed)
    span = (ams.support(np.eye(ams.k)) + ams.support(-np.eye(ams.k))) / 2.0
    return rng.uniform(-1.0, 1.0, (n, ams.k)) * span * rng.uniform(0.05, 1.5, (n, 1))


SETS = {"rotor8": lambda: load_set("rotor8"), "hexarotor": lambda: hexarotor(3)}


# ----------------------------------------------------------------------------- tests
@pytest.mark.parametrize("airmode", ["disabled", "rp", "rpy"])
@pytest.mark.parametrize("name", list(SETS))
def test_matches_the_reference_written_from_the_algorithm(name, airmode):
    ams = SETS[name]()
    d = demands(ams, 300, seed=5)
    res = allocate(ams, d, method="px4", options={"airmode": airmode})
    u_trim = allocate(ams, np.zeros(ams.k), method="px4").u[0]
    ref = np.array([reference(ams.B, ams.u_min, ams.u_max, u_trim, row, airmode=airmode) for row in d])
    assert_allclose(res.u, ref, rtol=0, atol=1e-12 * float(np.max(ams.u_max - ams.u_min)), err_msg=f"{name} {airmode}")


@pytest.mark.parametrize("airmode", ["disabled", "rp", "rpy"])
@pytest.mark.parametrize("name", list(SETS))
def test_limits_are_never_violated_and_hover_is_the_trim(name, airmode):
    ams = SETS[name]()
    res = allocate(ams, demands(ams, 2000, seed=6), method="px4", options={"airmode": airmode})
    assert np.all(res.u >= ams.u_min) and np.all(res.u <= ams.u_max)
    zero = allocate(ams, np.zeros(ams.k), method="px4", options={"airmode": airmode})
    assert zero.status.tolist() == ["met"] and zero.error[0] <= 1e-12 * ams.size


@pytest.mark.parametrize("name", list(SETS))
def test_yaw_is_given_up_first_and_thrust_only_reduced(name):
    """Airmode disabled.  Demands whose thrust and attitude part fits within the limits (the yaw-free mix is
    inside the box): where the final command needed no clipping, every attitude channel is produced exactly and the
    whole shortfall is in yaw and (reduced) thrust; the yaw produced has the demand's sign and at most its size,
    and thrust is never raised above the demand."""
    ams = SETS[name]()
    k = ams.k
    d = demands(ams, 3000, seed=7)
    res = allocate(ams, d, method="px4")
    P = np.linalg.pinv(ams.B)
    u_trim = allocate(ams, np.zeros(k), method="px4").u[0]
    no_yaw = d.copy()
    no_yaw[:, -1] = 0.0
    fits = np.all((u_trim + no_yaw @ P.T >= ams.u_min) & (u_trim + no_yaw @ P.T <= ams.u_max), axis=1)
    err = res.achieved - d
    unmet = res.status == "unmet"
    tol = 1e-9 * ams.size
    attitude = list(range(1, k - 1))
    kept = fits & unmet & np.all(np.abs(err[:, attitude]) <= tol, axis=1)
    # most yaw-limited demands keep attitude exactly (the rest were cut by the final clip)
    assert np.count_nonzero(kept) >= 0.5 * np.count_nonzero(fits & unmet) > 20
    yaw_made, yaw_asked = res.achieved[kept, -1], d[kept, -1]
    assert np.all(yaw_made * yaw_asked >= -tol) and np.all(np.abs(yaw_made) <= np.abs(yaw_asked) + tol)
    assert np.all(err[kept, 0] <= tol)  # thrust at most the demand: only ever reduced to make room
    assert np.all(np.abs(err[kept, -1]) + np.abs(err[kept, 0]) > tol)  # the shortfall is in yaw or thrust


def test_options_are_checked():
    ams = load_set("rotor8")
    with pytest.raises(InputError) as info:
        allocate(ams, np.zeros(3), method="px4", options={"thrust": 0, "yaw": 0})
    assert_message(info, "thrust", "yaw", "different channels", "channel 0")
    with pytest.raises(InputError) as info:
        allocate(ams, np.zeros(3), method="px4", options={"airmode": "on"})
    assert_message(info, "airmode", "disabled, rp, rpy", "'on'")
    with pytest.raises(InputError) as info:
        allocate(ams, np.zeros(3), method="px4", options={"yaw": 3})
    assert_message(info, "yaw", "channel index", "[-3, 3)", "None", "3")
    with pytest.raises(InputError) as info:
        allocate(ams, np.zeros(3), method="px4", options={"yaw_margin": -0.1})
    assert_message(info, "yaw_margin", "non-negative", "-0.1")


def test_a_rate_limited_frame_is_the_static_answer_clipped_to_the_frame():
    """PX4 limits slew rates after allocating: each frame is the position-limited answer clipped to its bounds."""
    from alloc.allocation import simulate

    ams = load_set("rotor8")
    t = np.arange(80) * 0.01
    d = np.stack([np.zeros_like(t), 10.0 * np.sin(8 * t), 3.0 * np.sign(np.sin(5 * t))], axis=1)
    sim = simulate(ams, d, method="px4", rate_limits=np.full(ams.m, 4.0), dt=0.01)
    static = allocate(ams, d, method="px4").u
    assert_allclose(sim.u, np.clip(static, sim.lower, sim.upper), rtol=0, atol=0)
    assert np.max(np.abs(np.diff(sim.u, axis=0))) <= 4.0 * 0.01 * (1 + 1e-12)


def test_named_case_quad_x_gives_up_yaw_before_roll():
    """``quad-x`` by hand: u in [0, 1] about hover 0.5, P = pinv(B) has columns [1, 1, 1, 1] (thrust) and
    [-1, 1, 1, -1] / 4, [1, -1, 1, -1] / 4, [1, 1, -1, -1] / 4.  Roll 0.2 gives [0.45, 0.55, 0.55, 0.45] (fits);
    yaw 10 adds 2.5 [1, 1, -1, -1]: [2.95, 3.05, -1.95, -2.05].  The yaw gains are -7.2, -7.6 (above 1.15, the
    raised upper limit) and -7.8, -8.2 (below 0): k_min + k_max = -8.2, so u = [0.9, 1, 0.1, 0] and the yaw made
    is 10 - 8.2 = 1.8; nothing is left beyond a limit, so the second move, the thrust step and the clip change
    nothing: roll and thrust exact, yaw given up."""
    B = np.array([[0.25, 0.25, 0.25, 0.25],    # n_z per unit command
                  [-1.0, 1.0, 1.0, -1.0],      # roll
                  [1.0, -1.0, 1.0, -1.0],      # pitch
                  [1.0, 1.0, -1.0, -1.0]])     # yaw
    ams = AttainableMomentSet(B, np.zeros(4), np.ones(4), origin=B @ np.full(4, 0.5))
    res = allocate(ams, np.array([[0.0, 0.2, 0.0, 10.0]]), method="px4")
    assert_allclose(res.u[0], [0.9, 1.0, 0.1, 0.0], rtol=0, atol=1e-14)
    assert_allclose(res.achieved[0], [0.0, 0.2, 0.0, 1.8], rtol=0, atol=1e-14)
    assert res.status.tolist() == ["unmet"]
