"""Value tests of frames, channels, rotors and trim: hand-derived rotations, messages, edge branches.

Trim cases use quad4 with a reference geometry (S_ref = 0.1 m², s = 0.8 m, c̄ = 0.25 m) and *no gravity*
(g = 0), so the force balance is the aerodynamic force alone and its solution is known in closed form:
with the air along the control x axis at V = 8 m/s and Φ = 0 the body sees α = Θ, β = 0, and the dynamic
pressure times the area is qS = ½ · 1.225 · 8² · 0.1 = 3.92 N.  A coefficient C_X(α) then puts the trim at
its root.  (With g = 0 and C_Y = 0 the y equation is identically zero, so the Newton matrix is singular and
the least-squares step is taken.)
"""

from __future__ import annotations

import inspect
import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from alloc.aircraft import load_plant, rotor_forces_moments, thrust_directions, trim
from alloc.aircraft.aero import BuildUpModel
from alloc.aircraft.channels import check_channels
from alloc.aircraft.frames import body_from_control, flow_angles, gravity_body
from alloc.aircraft.plant import Aero
from alloc.aircraft.rotors import force_moment_matrix
from alloc.aircraft.tables import AeroTable
from alloc.aircraft.trim import NoAero, aero_forces_moments, default_aero_model
from alloc.errors import InputError, ShapeError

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
    with pytest.raises(InputError, match=r"^channels must be distinct names from n_z, p_dot, q_dot, r_dot; got n_z, n_z$"):
        check_channels(("n_z", "n_z"))
    with pytest.raises(InputError, match=r"^channels must be distinct names from n_z, p_dot, q_dot, r_dot; got \(none\)$"):
        check_channels(())


def test_load_factor_of_a_single_precision_thrust_is_double():
    """n_z = T / (m g) with T given as float32 (exact in float64): the float64 quotient, 1 / 14.715 for T = 1 N."""
    from alloc.aircraft.channels import to_channels

    out = to_channels(QUAD, np.float32([1.0]), np.zeros((1, 3)), channels=("n_z",))
    assert out.dtype == np.float64
    assert out[0, 0] == 1.0 / (1.5 * 9.81)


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
    with pytest.raises(ShapeError, match=r"^u has length 3; expected 4$"):
        rotor_forces_moments(QUAD, [1.0, 2.0, 3.0])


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
    """C_X = 0.1 (α - 0.2): the balance is linear in α = Θ, so one step finds the root Θ = 0.2, Φ = 0.  At the trim: force (0, 0, qS C_Z) = 0, moment (0, qS c̄ C_m, 0) = (0, 0.049, 0),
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
    "kwargs,pattern",
    [
        ({"v_control": [1.0, 2.0]}, r"^v_control must have shape \(n, 3\); got \(2,\)$"),
        ({"v_control": np.zeros((0, 3))}, r"^v_control must have shape \(n, 3\); got \(0, 3\)$"),
        ({"v_control": [np.inf, 0.0, 0.0]}, r"^v_control must be finite$"),
        ({"v_control": [1.0, 0.0, 0.0], "tol_n": 0.0}, r"^tol_n must be positive and max_iter >= 1; got 0.0, 50$"),
        ({"v_control": [1.0, 0.0, 0.0], "max_iter": 0}, r"^tol_n must be positive and max_iter >= 1; got 1e-08, 0$"),
    ],
)
def test_trim_input_messages(kwargs, pattern):
    with pytest.raises(InputError, match=pattern):
        trim(QUAD, aero=NoAero(), **kwargs)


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
