"""Rotor thrust directions and force/moment rows derived by hand: an oblique tilt axis, an untilted quad, input checks."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose

from alloc.aircraft import load_plant, rotor_forces_moments, thrust_directions
from alloc.aircraft.plant import Aero
from alloc.aircraft.rotors import force_moment_matrix
from alloc.errors import ShapeError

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




# ------------------------------------------------------------------------------------ rotors
def _skewed_plant():
    """quad4 with rotor 0 at (1, 2, 0) tilting about k = (1, 0, -1)/sqrt2 (not perpendicular to its thrust axis
    (0, 0, -1)); the others keep k = (1, 0, 0)."""
    k = np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0)
    r0 = replace(QUAD.rotors[0], position_m=np.array([1.0, 2.0, 0.0]), tilt_axis=k)
    return replace(QUAD, rotors=(r0,) + QUAD.rotors[1:])


# Rodrigues by hand for rotor 0 tilted 60°: v c + (k x v) s + k (k.v)(1 - c) with k.v = 1/sqrt2,
# k x v = (0, 1/sqrt2, 0): (0, 0, -1/2) + (0, sqrt3/(2 sqrt2), 0) + (1/4, 0, -1/4) = (1/4, sqrt6/4, -3/4).
# Rotor 1 tilted 90° about x: (0, 0, -1) -> (0, 1, 0).
A0 = np.array([0.25, math.sqrt(6.0) / 4.0, -0.75])
TILTS = np.radians([60.0, 90.0, 0.0, 0.0])


def test_tilt_about_an_oblique_axis_by_hand():
    a = thrust_directions(_skewed_plant(), TILTS)
    assert_allclose(a, [A0, [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [0.0, 0.0, -1.0]], rtol=0, atol=1e-15)


def test_force_moment_rows_of_an_oblique_rotor_by_hand():
    """Per unit u: thrust along -z is 3/4 k_T; the moment is r x (k_T a) - spin k_N a with r = (1, 2, 0):
    r x a = (2(-3/4), 3/4, sqrt6/4 - 1/2), spin +1.  Rows in the order asked for."""
    plant = _skewed_plant()
    kT, kN = plant.thrust_per_u, plant.torque_per_u
    moment = kT * np.array([-1.5, 0.75, math.sqrt(6.0) / 4.0 - 0.5]) - kN * A0
    F = force_moment_matrix(plant, TILTS, channels=("r_dot", "n_z", "q_dot", "p_dot"))
    assert F.shape == (4, 4) and F.flags["C_CONTIGUOUS"]
    assert_allclose(F[:, 0], [moment[2], 0.75 * kT, moment[1], moment[0]], rtol=1e-14, atol=0)
    assert_allclose(force_moment_matrix(plant, TILTS, channels="p_dot")[0, 0], moment[0], rtol=1e-14)
    force, total = rotor_forces_moments(plant, [1.0, 0.0, 0.0, 0.0], TILTS)
    assert_allclose(force, kT * A0, rtol=1e-14, atol=1e-30)
    assert_allclose(total, moment, rtol=1e-14, atol=0)


def test_untilted_quad_force_moment_matrix_by_hand():
    """quad4, no tilt: T = k_T per unit u; (L, M, N) = r x (0, 0, -k_T) + spin k_N (0, 0, 1) = (-y k_T, x k_T, spin k_N)."""
    kT, kN = QUAD.thrust_per_u, QUAD.torque_per_u
    pos = np.array([r.position_m for r in QUAD.rotors])
    spin = np.array([r.spin for r in QUAD.rotors], dtype=float)
    F = force_moment_matrix(QUAD)
    assert_allclose(F, np.vstack([np.full(4, kT), -pos[:, 1] * kT, pos[:, 0] * kT, spin * kN]), rtol=1e-14, atol=1e-30)


def test_rotor_inputs_are_checked():
    with pytest.raises(ShapeError) as info:
        rotor_forces_moments(QUAD, [1.0, 2.0, 3.0])
    assert_message(info, "u", "length 3", "4")


