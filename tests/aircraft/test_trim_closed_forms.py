"""Trim against closed forms, its statuses and its messages.

Trim cases use quad4 with a reference geometry (S_ref = 0.1 m², s = 0.8 m, c̄ = 0.25 m) and *no gravity*
(g = 0), so the force balance is the aerodynamic force alone and its solution is known in closed form:
with the air along the control x axis at V = 8 m/s and Φ = 0 the body sees α = Θ, β = 0, and the dynamic
pressure times the area is qS = ½ · 1.225 · 8² · 0.1 = 3.92 N.  A coefficient C_X(α) then puts the trim at
its root.  (With g = 0 and C_Y = 0 the y equation is identically zero, so the Newton matrix is singular and
the least-squares step is taken.)
"""

from __future__ import annotations

import inspect
import warnings
from dataclasses import replace

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose, assert_array_equal

from alloc.aircraft import load_plant, trim
from alloc.aircraft.aero import BuildUpModel
from alloc.aircraft.plant import Aero
from alloc.aircraft.tables import AeroTable
from alloc.aircraft.trim import NoAero, aero_forces_moments, default_aero_model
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




# -------------------------------------------------------------------------------------- trim
class _Coefficients:
    """C_X = f(α) (f given), C_Z and C_m constants, the rest zero."""

    def __init__(self, fx, cz=0.0, cm=0.0):
        self.fx, self.cz, self.cm = fx, cz, cm

    def coefficients(self, alpha_rad, beta_rad):
        a = np.atleast_1d(np.asarray(alpha_rad, float))
        out = np.zeros((a.size, 6))
        out[:, 0] = self.fx(a)
        out[:, 2] = self.cz
        out[:, 4] = self.cm
        return out


LINEAR = _Coefficients(lambda a: 0.1 * (a - 0.2), cm=0.05)
STEEP = _Coefficients(lambda a: 0.1 * np.tanh(20.0 * (a - 0.2)))


def test_trim_linear_force_in_one_least_squares_step():
    """C_X = 0.1 (α - 0.2): the balance is linear in α = Θ, so one step finds the root Θ = 0.2, Φ = 0.
    At the trim: force (0, 0, qS C_Z) = 0, moment (0, qS c̄ C_m, 0) = (0, 0.049, 0),
    thrust 0 (C_Z = 0, g = 0) is not negative: converged."""
    r = trim(NO_G, V8, aero=LINEAR)
    assert list(r.status) == ["converged"]
    assert_array_equal(r.iterations, [1])
    assert r.iterations.dtype.kind == "i"
    # the central-difference slope carries rounding of 1e-16 / 1e-6: Θ to 1e-10
    assert r.theta[0] == pytest.approx(0.2, abs=1e-10) and r.phi[0] == 0.0
    assert r.alpha[0] == pytest.approx(0.2, abs=1e-10) and r.beta[0] == 0.0
    assert r.thrust[0] == 0.0
    assert_allclose(r.aero_force, [[0.0, 0.0, 0.0]], atol=1e-10)
    assert_allclose(r.aero_moment, [[0.0, QS * 0.25 * 0.05, 0.0]], rtol=1e-14, atol=1e-12)
    assert r.v_control.dtype == np.float64


def test_trim_reports_negative_thrust():
    """C_Z = -0.5 (an aerodynamic pull up, g = 0): the balance needs thrust qS C_Z = -1.96 N: negative_thrust."""
    r = trim(NO_G, V8, aero=_Coefficients(lambda a: 0.1 * (a - 0.2), cz=-0.5))
    assert list(r.status) == ["negative_thrust"]
    assert r.thrust[0] == pytest.approx(-0.5 * QS, rel=1e-14)


def test_trim_damped_steps_for_a_steep_force():
    """C_X = 0.1 tanh(20 (α - 0.2)): the first Newton step (about 37 rad) overshoots and must be halved
    several times; the damped iteration still ends at Θ = 0.2, Φ = 0, after more than one iteration."""
    r = trim(NO_G, V8, aero=STEEP)
    assert list(r.status) == ["converged"]
    assert r.theta[0] == pytest.approx(0.2, abs=1e-9) and abs(r.phi[0]) <= 1e-12
    assert 2 <= r.iterations[0] <= 50


def test_trim_stalls_where_no_attitude_helps():
    """A constant C_X = 0.5 (g = 0): the residual qS C_X = 1.96 N does not depend on the attitude, no step
    lowers it: one iteration, not converged, level."""
    r = trim(NO_G, V8, aero=_Coefficients(lambda a: np.full_like(a, 0.5)))
    assert list(r.status) == ["not_converged"]
    assert_array_equal(r.iterations, [1])
    assert r.theta[0] == 0.0 and r.phi[0] == 0.0
    assert r.residual[0] == pytest.approx(0.5 * QS, rel=1e-15)


def test_trim_residual_equal_to_the_tolerance_is_not_converged():
    """Converged means residual < tol_n.  The initial residual of the linear case is qS |C_X(0)| = 3.92 * 0.02:
    with tol_n equal to it the point still iterates (and converges).  The steep case after one iteration has
    some residual r1: with tol_n = r1 and one iteration it is not converged; with more it goes on."""
    r0 = abs(0.5 * 1.225 * 8.0**2 * 0.1 * (0.1 * (0.0 - 0.2)))
    r = trim(NO_G, V8, aero=LINEAR, tol_n=r0)
    assert list(r.status) == ["converged"] and r.iterations[0] == 1
    r1 = trim(NO_G, V8, aero=STEEP, max_iter=1).residual[0]
    assert r1 > 1e-6
    once = trim(NO_G, V8, aero=STEEP, tol_n=r1, max_iter=1)
    assert once.residual[0] == r1 and list(once.status) == ["not_converged"]
    more = trim(NO_G, V8, aero=STEEP, tol_n=r1)
    assert list(more.status) == ["converged"] and more.iterations[0] >= 2


def test_trim_singular_newton_matrix_for_several_points():
    """Two air speeds with the linear C_X: both trim at Θ = 0.2 (α = Θ whatever V)."""
    r = trim(NO_G, [[8.0, 0.0, 0.0], [6.0, 0.0, 0.0]], aero=LINEAR)
    assert list(r.status) == ["converged", "converged"]
    assert_allclose(r.theta, [0.2, 0.2], atol=1e-10)


@pytest.mark.parametrize(
    "kwargs,parts",
    [
        ({"v_control": [1.0, 2.0]}, ("v_control", "(n, 3)", "(2,)")),
        ({"v_control": np.zeros((0, 3))}, ("v_control", "(n, 3)", "(0, 3)")),
        ({"v_control": [np.inf, 0.0, 0.0]}, ("v_control", "finite")),
        ({"v_control": [1.0, 0.0, 0.0], "tol_n": 0.0}, ("tol_n", "positive", "max_iter >= 1", "0.0, 50")),
        ({"v_control": [1.0, 0.0, 0.0], "max_iter": 0}, ("tol_n", "positive", "max_iter >= 1", "1e-08, 0")),
    ],
)
def test_trim_input_messages(kwargs, parts):
    with pytest.raises(InputError) as info:
        trim(QUAD, aero=NoAero(), **kwargs)
    assert_message(info, *parts)


def test_trim_defaults_and_one_iteration_allowed():
    assert inspect.signature(trim).parameters["max_iter"].default == 50
    r = trim(NO_G, [8, 0, 0], aero=LINEAR, max_iter=1)  # integers accepted, reported as floats
    assert r.v_control.dtype == np.float64 and list(r.status) == ["converged"]


def test_no_aero_model_and_plants_without_aero():
    c = NoAero().coefficients(np.zeros(4), np.zeros(4))
    assert c.shape == (4, 6) and not c.any()
    force, moment = aero_forces_moments(QUAD, NoAero(), np.array([[5.0, 1.0, 0.0], [0.0, 0.0, 2.0]]))
    assert force.shape == moment.shape == (2, 3)
    assert not force.any() and not moment.any()


def test_default_aero_model_prefers_the_committed_table():
    """evtol8 has data/aero/evtol8.csv: its table; quad4 given an [aero] block has no committed table: a table built
    for its own geometry (the same grid), whose values are its build-up model's at the nodes."""
    assert isinstance(default_aero_model(EVTOL), AeroTable)
    plant = replace(QUAD, aero=AERO)
    model = default_aero_model(plant)
    assert isinstance(model, AeroTable)
    alpha, beta = np.radians([10.0, -30.0]), np.radians([5.0, 0.0])
    assert_allclose(model.coefficients(alpha, beta), BuildUpModel(plant).coefficients(alpha, beta), rtol=0, atol=1e-12)
    assert model.coefficients(np.array([0.1]), np.array([0.0])).shape == (1, 6)
    assert isinstance(default_aero_model(QUAD), NoAero)
