"""Uncertainty: one parameter's distribution changed, the direction and the size of its effect predicted.

The plant is quad4 (no aerodynamics): its disturbance set is the tilt-thrust
segment ``Δn_z ∈ [0, 1/cos²20° - 1]`` on the n_z axis, which depends on neither
the mass, C_T nor the inertia, so the required scales ``a_RMS`` are the
nominal ones in every sample and each sample's attainable scale follows from
its margin: ``a_AMS = a_RMS / (1 - m)`` (eq. 32).

What each parameter does to the effectiveness matrix (rows n_z = T/(m g),
(ṗ, q̇, ṙ) = I⁻¹ M; quad4's rotors thrust straight up, so the yaw row is the
reaction torque alone):

- mass m → r m: the n_z row is divided by r, the angular rows are unchanged:
  AMS' = diag(1/r, 1, 1, 1) AMS;
- C_T → r C_T: the n_z, ṗ, q̇ rows are multiplied by r: AMS' = diag(r, r, r, 1) AMS
  (C_T and C_N both → r: AMS' = r AMS);
- inertia → s I: the angular rows are divided by s: AMS' = diag(1, 1/s, 1/s, 1/s) AMS.

For AMS' = S·AMS (S diagonal) and the ray from hover h along d:
``h + λ d ∈ S·AMS ⇔ S⁻¹h + λ S⁻¹d ∈ AMS``, so ``λ'(d)`` is the nominal set's
ray scale from the origin ``S⁻¹h`` along ``S⁻¹d``.  On the ±n_z axis this is
closed form: with all four rotors at ω_max the moments cancel, so
``λ(+n_z) = N_max - 1``, ``N_max = 4 k_T ω_max² / (m g)``, and
``λ(-n_z) = 1 - N_min`` with ω_min.

Sampling a point distribution (``low = high``) gives that value in every
sample; deleting the line of :func:`perturbed_plant` that applies a
parameter makes every sample nominal, and these tests fail.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet, boundary_scale
from alloc.aircraft import effectiveness_matrix, load_plant
from alloc.aircraft.plant import Aero
from alloc.controllability import uncertainty as unc
from alloc.controllability.requirements import Requirements
from alloc.controllability.rms import analyse
from alloc.controllability.uncertainty import analyse_uncertainty, perturbed_plant
from alloc.errors import InputError, OriginOutsideError

QUAD = load_plant("quad4")
MG = 1.5 * 9.81
K_T = 0.11 * 1.225 * 0.25**4 / (4 * math.pi**2)  # C_T ρ D⁴ / (4π²) [N s²]
N_MAX = 4 * K_T * 1100.0**2 / MG  # all four rotors at ω_max, in n_z [1]: 4.3926...
N_MIN = 4 * K_T * 50.0**2 / MG
TILT_NZ = 1 / math.cos(math.radians(20.0)) ** 2 - 1  # the disturbance's Δn_z extent
MANEUVER_NZ = 3.0 / 9.81
# 7 x 7 x 12 grid: contains ±n_z (β1 = 0, π) and the six angular axes (β1 = π/2, β2 ∈ {0, π/2, π}, ...)
REQ = Requirements(velocity_counts=(2, 2, 2), n_phi=2, n_theta=2, n_beta=(7, 7, 12))


def _point(plant, **values):
    """The plant with a point distribution (low = high) on each named parameter."""
    spec = {name: {"distribution": "uniform", "low": np.atleast_1d(float(v)), "high": np.atleast_1d(float(v))}
            for name, v in values.items()}
    return replace(plant, uncertainty=spec)


@pytest.fixture(scope="module")
def nominal():
    return analyse(QUAD, REQ)


def _axis(directions, k):
    """Index of the grid direction closest to +e_k and to -e_k (each within 1e-14)."""
    out = []
    for sign in (1.0, -1.0):
        e = np.zeros(directions.shape[1])
        e[k] = sign
        i = int(np.argmin(np.linalg.norm(directions - e, axis=1)))
        assert np.linalg.norm(directions[i] - e) < 1e-14
        out.append(i)
    return out


def _attainable(res, nominal):
    """Each sample's a_AMS from its margins: a_RMS / (1 - m) (a_RMS is the nominal one in every sample)."""
    return nominal.a_required[None, :] / (1.0 - res.margins)


def test_quad4_requirements_do_not_depend_on_mass_thrust_or_inertia(nominal):
    """The premise: the disturbance set is the n_z segment [0, 1/cos²20° - 1]; a_RMS(±n_z) is known."""
    pts = nominal.disturbance.points
    assert np.all(pts[:, 1:] == 0.0)
    assert pts[:, 0].min() == 0.0 and pts[:, 0].max() == pytest.approx(TILT_NZ, rel=1e-13)
    up, down = _axis(nominal.directions, 0)
    assert nominal.a_required[up] == pytest.approx(TILT_NZ + MANEUVER_NZ, rel=1e-13)
    assert nominal.a_required[down] == pytest.approx(MANEUVER_NZ, rel=1e-13)
    assert nominal.a_attainable[up] == pytest.approx(N_MAX - 1, rel=1e-13)
    assert nominal.a_attainable[down] == pytest.approx(1 - N_MIN, rel=1e-13)
    heavy = perturbed_plant(QUAD, {"mass_kg": np.array([2.0])})
    assert_allclose(analyse(heavy, REQ).a_required, nominal.a_required, rtol=1e-13)


def test_heavier_aircraft_loses_upward_authority_by_the_predicted_ratio(nominal):
    """mass 1.5 → 2.25 kg (r = 1.5): λ(+n_z) = N_max/r - 1 = 1.92842 (from 3.39263, ratio 0.56841);
    λ(-n_z) = 1 - N_min/r grows; every direction follows λ'(d) = λ(diag(r, 1, 1, 1) d) from (r, 0, 0, 0)."""
    r = 1.5
    res = analyse_uncertainty(_point(QUAD, mass_kg=1.5 * r), REQ, n_samples=2, seed=0)
    a = _attainable(res, nominal)
    up, down = _axis(nominal.directions, 0)
    assert_allclose(a[:, up], N_MAX / r - 1, rtol=1e-12)
    assert_allclose(a[:, down], 1 - N_MIN / r, rtol=1e-12)
    assert a[0, up] / nominal.a_attainable[up] == pytest.approx((N_MAX / r - 1) / (N_MAX - 1), rel=1e-12)
    assert a[0, up] < nominal.a_attainable[up] and a[0, down] > nominal.a_attainable[down]
    B = effectiveness_matrix(QUAD)
    reference = AttainableMomentSet(B, QUAD.u_min, QUAD.u_max, origin=[r, 0, 0, 0])
    want = boundary_scale(reference, nominal.directions * [r, 1, 1, 1])
    assert_allclose(a[0], want, rtol=1e-9)
    assert_allclose(res.margins[0], 1 - nominal.a_required / want, rtol=1e-9, atol=1e-12)


def test_upward_margin_falls_with_every_sampled_mass():
    """A spread of masses (uniform 1.2 .. 2.4 kg, 8 Latin-hypercube samples): each sample's +n_z margin is
    1 - (TILT + 3/9.81) / (N_max m0/m - 1), so it falls as the mass grows."""
    plant = replace(QUAD, uncertainty={"mass_kg": {"distribution": "uniform", "low": np.array([1.2]), "high": np.array([2.4])}})
    res = analyse_uncertainty(plant, REQ, n_samples=8, seed=4)
    mass = np.array([s["mass_kg"][0] for s in res.samples])
    up, _ = _axis(res.directions, 0)
    want = 1 - (TILT_NZ + MANEUVER_NZ) / (N_MAX * 1.5 / mass - 1)
    assert_allclose(res.margins[:, up], want, rtol=1e-12)
    order = np.argsort(mass)
    assert np.all(np.diff(res.margins[order, up]) < 0)


def test_thrust_coefficient_scales_the_thrust_channels_by_the_ratio(nominal):
    """C_T 0.11 → 0.143 (r = 1.3): the set's n_z top 1 + λ(+n_z) = r N_max and bottom 1 - λ(-n_z) = r N_min;
    every direction: λ'(d) = λ(diag(1/r, 1/r, 1/r, 1) d) from (1/r, 0, 0, 0)."""
    r = 1.3
    res = analyse_uncertainty(_point(QUAD, thrust_coefficient=0.11 * r), REQ, n_samples=1)
    a = _attainable(res, nominal)[0]
    up, down = _axis(nominal.directions, 0)
    assert 1 + a[up] == pytest.approx(r * N_MAX, rel=1e-12)
    assert 1 - a[down] == pytest.approx(r * N_MIN, rel=1e-10)
    B = effectiveness_matrix(QUAD)
    reference = AttainableMomentSet(B, QUAD.u_min, QUAD.u_max, origin=[1 / r, 0, 0, 0])
    assert_allclose(a, boundary_scale(reference, nominal.directions / [r, r, r, 1]), rtol=1e-9)


def test_thrust_and_torque_coefficients_together_scale_the_whole_set(nominal):
    """C_T and C_N both × 1.3: AMS' = 1.3 AMS, so λ'(d) = 1.3 λ(d) from hover/1.3, in all 588 directions."""
    r = 1.3
    res = analyse_uncertainty(_point(QUAD, thrust_coefficient=0.11 * r, torque_coefficient=0.0055 * r), REQ, n_samples=1)
    a = _attainable(res, nominal)[0]
    reference = AttainableMomentSet(effectiveness_matrix(QUAD), QUAD.u_min, QUAD.u_max, origin=[1 / r, 0, 0, 0])
    assert_allclose(a, r * boundary_scale(reference, nominal.directions), rtol=1e-9)
    # yaw comes from C_N alone: C_N × 1.3 by itself scales ±ṙ authority by exactly 1.3 (n_z, ṗ, q̇ rows unchanged)
    yaw = analyse_uncertainty(_point(QUAD, torque_coefficient=0.0055 * r), REQ, n_samples=1)
    for i in _axis(nominal.directions, 3):
        assert _attainable(yaw, nominal)[0, i] == pytest.approx(r * nominal.a_attainable[i], rel=1e-11)


def test_inertia_scale_divides_every_angular_authority(nominal):
    """Inertia × 1.25: ±ṗ, ±q̇, ±ṙ authority × 0.8 exactly, ±n_z unchanged; every direction λ'(d) = λ(diag(1, s, s, s) d)."""
    s = 1.25
    res = analyse_uncertainty(_point(QUAD, inertia_scale=s), REQ, n_samples=1)
    a = _attainable(res, nominal)[0]
    for k in (1, 2, 3):
        for i in _axis(nominal.directions, k):
            assert a[i] == pytest.approx(nominal.a_attainable[i] / s, rel=1e-12), (k, i)
    for i in _axis(nominal.directions, 0):
        assert a[i] == pytest.approx(nominal.a_attainable[i], rel=1e-12)
    assert_allclose(a, boundary_scale(nominal.ams, nominal.directions * [1, s, s, s]), rtol=1e-9)


class RollingMoment:
    """Constant C_l = 0.2, every other coefficient 0: ṗ_required = -q S s C_l / Ixx at every envelope corner."""

    def coefficients(self, alpha_rad, beta_rad):
        out = np.zeros((np.asarray(alpha_rad).size, 6))
        out[:, 3] = 0.2
        return out


def test_aero_scale_scales_the_disturbance_set(monkeypatch):
    """aero_scale 1.6 on a pure rolling moment: the disturbance ṗ = -89.5067 rad/s² becomes -143.211 rad/s²
    (no force, so the trim stays level and nothing else moves); in (ṗ, q̇) the set D is a segment, so its
    exact containment scale falls by exactly 1/1.6 and the -ṗ margin is 1 - (1.6 x 89.5067 + 90°/s²)/a_AMS."""
    plant = replace(QUAD, aero=Aero(0.1, 0.8, 0.25, None, None, None, None, ()))
    monkeypatch.setattr(unc, "default_aero_model", lambda p: RollingMoment())
    req = REQ.with_(channels=("p_dot", "q_dot"), n_beta=(24,))
    base = analyse(plant, req, aero=RollingMoment())
    res = analyse_uncertainty(_point(plant, aero_scale=1.6), req, n_samples=1)
    assert res.disturbance_scales[0] == pytest.approx(base.exact.disturbance_scale / 1.6, rel=1e-12)
    p_required = 0.5 * 1.225 * 137.0 * 0.1 * 0.8 * 0.2 / 0.015
    assert p_required == pytest.approx(89.50666666666668, rel=1e-15)
    back = _axis(base.directions, 0)[1]  # -ṗ
    want = 1 - (1.6 * p_required + math.radians(90.0)) / base.a_attainable[back]
    assert res.margins[0, back] == pytest.approx(want, rel=1e-12)


# ------------------------------------------------------------- errors in a sample
def test_a_sample_that_cannot_hover_has_minus_infinite_margins_and_zero_scales():
    """C_T × 0.2: all rotors at ω_max give 0.2 x 4.39 = 0.879 g < 1 g, so hover lies outside the sample's AMS
    (analyse raises OriginOutsideError for that plant) and the sample reports every margin -inf, both scales 0."""
    weak = _point(QUAD, thrust_coefficient=0.11 * 0.2)
    assert 0.2 * N_MAX < 1
    with pytest.raises(OriginOutsideError):
        analyse(perturbed_plant(QUAD, {"thrust_coefficient": np.array([0.022])}), REQ)
    res = analyse_uncertainty(weak, REQ, n_samples=2)
    assert np.all(res.margins == -np.inf)
    assert np.all(res.required_scales == 0.0) and np.all(res.disturbance_scales == 0.0)
    with np.errstate(invalid="ignore"):  # the quantiles of -inf margins: see the last test
        assert res.to_dict()["controllable"]["mean"] == 0.0


def test_an_input_error_in_a_sample_is_raised_not_turned_into_margins():
    """A non-positive sampled mass is an input error, not a lost hover: it propagates with its message."""
    with pytest.raises(InputError, match=r"a sampled mass must be positive; got -1.0"):
        analyse_uncertainty(_point(QUAD, mass_kg=-1.0), REQ, n_samples=1)


def test_an_error_that_is_not_a_lost_hover_is_not_swallowed(monkeypatch):
    """Only OriginOutsideError means 'hover lost'; any other InputError raised inside the analysis propagates."""

    def broken(*args, **kwargs):
        raise InputError("directions must be finite")

    monkeypatch.setattr(unc, "analyse", broken)
    with pytest.raises(InputError, match="directions must be finite"):
        analyse_uncertainty(_point(QUAD, mass_kg=1.5), REQ, n_samples=1)


def test_a_non_positive_sampled_inertia_scale_is_an_input_error():
    with pytest.raises(InputError, match=r"a sampled inertia_scale must be positive; got -0.5"):
        analyse_uncertainty(_point(QUAD, inertia_scale=-0.5), REQ, n_samples=1)


def test_a_non_positive_sampled_thrust_coefficient_is_an_input_error():
    with pytest.raises(InputError, match=r"a sampled thrust_coefficient must be positive; got -0.11"):
        analyse_uncertainty(_point(QUAD, thrust_coefficient=-0.11), REQ, n_samples=1)


def test_quantiles_of_lost_samples_are_minus_infinity():
    """Two samples, both hover lost: every margin metric is -inf in both, so are its 5/50/95 % quantiles."""
    res = analyse_uncertainty(_point(QUAD, thrust_coefficient=0.11 * 0.2), REQ, n_samples=2)
    with np.errstate(invalid="ignore"):
        summary = res.to_dict()
    assert summary["min_margin"]["quantiles_5_50_95"] == [-np.inf, -np.inf, -np.inf]
