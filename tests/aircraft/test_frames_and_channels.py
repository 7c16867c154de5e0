"""Frames and channels by hand: rotations, flow angles at the edges (no air, slow air, signed zeros), single precision
computed in double, channel selection and its messages."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose, assert_array_equal

from alloc.aircraft import load_plant
from alloc.aircraft.channels import check_channels
from alloc.aircraft.frames import body_from_control, flow_angles, gravity_body
from alloc.aircraft.plant import Aero
from alloc.errors import InputError

QUAD = load_plant("quad4")
EVTOL = load_plant("evtol8")
AERO = Aero(0.1, 0.8, 0.25, None, None, None, None, ())
# g = 0 makes the trims need (about) zero thrust; idle at omega = 0 keeps that within the rotor limits
# (quad4's omega_min of 50 rad/s would give a least thrust of 0.133 N: status exceeds_limits)
NO_G = replace(QUAD, g_m_s2=0.0, aero=AERO, omega_min_rad_s=0.0)
QS = 0.5 * 1.225 * 64.0 * 0.1  # 3.92 N at V = 8 m/s
V8 = [[8.0, 0.0, 0.0]]


def strict():
    ctx = warnings.catch_warnings()
    ctx.__enter__()
    warnings.simplefilter("error")
    return ctx




# ------------------------------------------------------------------------------------ frames
def test_rotations_for_scalar_angles_by_hand():
    """Roll 90° (Θ = 0): body y is control down, body z is control left: M_BC = [[1,0,0],[0,0,1],[0,-1,0]];
    pitch 90° (Φ = 0): M_BC = [[0,0,-1],[0,1,0],[1,0,0]].  Gravity (the third column) is body +y, then body +x."""
    M = body_from_control(math.pi / 2, 0.0)
    assert M.shape == (3, 3)
    assert_allclose(M, [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-16)
    assert_allclose(body_from_control(0.0, math.pi / 2), [[0, 0, -1], [0, 1, 0], [1, 0, 0]], atol=1e-16)
    g = gravity_body(math.pi / 2, 0.0)
    assert g.shape == (3,)
    assert_allclose(g, [0.0, 1.0, 0.0], atol=1e-16)
    assert_allclose(gravity_body(0.0, -math.pi / 2), [1.0, 0.0, 0.0], atol=1e-16)


def test_flow_angles_of_one_vector_and_of_slow_air():
    """(3, 0, 4): V = 5, α = atan2(4, 3), β = 0.  Below 1 m/s the angles are still computed:
    (0.3, 0.4, 0) has V = 0.5, β = asin(0.8); (0.3, 0, 0.4) has α = atan2(0.4, 0.3)."""
    speed, alpha, beta = flow_angles([3.0, 0.0, 4.0])
    assert speed == 5.0 and alpha == pytest.approx(math.atan2(4.0, 3.0), rel=1e-15) and beta == 0.0
    speed, alpha, beta = flow_angles([[0.3, 0.4, 0.0], [0.3, 0.0, 0.4]])
    assert_allclose(speed, [0.5, 0.5], rtol=1e-15)
    assert_allclose(beta, [math.asin(0.8), 0.0], rtol=1e-14, atol=0)
    assert_allclose(alpha, [0.0, math.atan2(0.4, 0.3)], rtol=1e-14, atol=0)


def test_flow_angles_without_air_are_zero_whatever_the_signed_zeros():
    """V = 0: α = β = 0, also for -0.0 components (atan2(0, -0) would be π); no warning for 0/0."""
    ctx = strict()
    try:
        speed, alpha, beta = flow_angles([[-0.0, 0.0, 0.0], [-0.0, 0.0, -0.0], [0.0, 0.0, 0.0]])
    finally:
        ctx.__exit__(None, None, None)
    assert_array_equal(speed, [0.0, 0.0, 0.0])
    assert_array_equal(alpha, [0.0, 0.0, 0.0])
    assert_array_equal(beta, [0.0, 0.0, 0.0])


def test_sideslip_of_tiny_pure_side_flow_is_a_right_angle():
    """v = (0, ±1e-155, 0): the computed V (sqrt of a subnormal square) is a little below |v|, so v / V
    exceeds 1 in magnitude; β must still be ±π/2, not NaN."""
    v = 1e-155
    speed, _, beta = flow_angles([[0.0, v, 0.0], [0.0, -v, 0.0]])
    assert abs(v / speed[0]) > 1.0  # the premise of the test
    assert_array_equal(beta, [math.pi / 2, -math.pi / 2])


def test_single_precision_angles_and_velocities_are_computed_in_double():
    """float32 inputs are taken at their (exact) float64 values: the results are float64 and equal to the
    float64 computation of the same numbers."""
    phi32, theta32 = np.float32([0.3, -0.7]), np.float32([0.2, 0.1])
    phi64, theta64 = phi32.astype(float), theta32.astype(float)
    for f in (body_from_control, gravity_body):
        out = f(phi32, theta32)
        assert out.dtype == np.float64
        assert_array_equal(out, f(phi64, theta64))
    v32 = np.float32([[7.3, -1.1, 2.9]])
    speed, alpha, beta = flow_angles(v32)
    assert speed.dtype == alpha.dtype == beta.dtype == np.float64
    assert speed[0] == math.sqrt(sum(float(x) ** 2 for x in v32[0]))


# ---------------------------------------------------------------------------------- channels
def test_channel_selection_forms_and_messages():
    assert check_channels("q_dot") == ("q_dot",)
    assert check_channels(["r_dot", "n_z"]) == ("r_dot", "n_z")
    with pytest.raises(InputError) as info:
        check_channels(("n_z", "n_z"))
    assert_message(info, "channels", "distinct", "n_z, p_dot, q_dot, r_dot", "n_z, n_z")
    with pytest.raises(InputError) as info:
        check_channels(())
    assert_message(info, "channels", "distinct", "n_z, p_dot, q_dot, r_dot", "(none)")


def test_load_factor_of_a_single_precision_thrust_is_double():
    """n_z = T / (m g) with T given as float32 (exact in float64): the float64 quotient, 1 / 14.715 for T = 1 N."""
    from alloc.aircraft.channels import to_channels

    out = to_channels(QUAD, np.float32([1.0]), np.zeros((1, 3)), channels=("n_z",))
    assert out.dtype == np.float64
    assert out[0, 0] == 1.0 / (1.5 * 9.81)


