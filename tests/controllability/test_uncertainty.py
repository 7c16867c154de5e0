"""Probabilistic controllability (:mod:`alloc.controllability.uncertainty`): samples against their declared
distributions, each parameter applied by hand, each sample the analysis of its own plant, a hand-made result's
probabilities, summary, arrays and convergence, the guards and the command.  The predicted size of each
parameter's effect is in test_uncertainty_effects.py.
"""

from __future__ import annotations

import json
import re
import warnings
from dataclasses import replace

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose

from alloc.aircraft import load_plant
from alloc.aircraft.aero import BuildUpModel
from alloc.cli import main
from alloc.controllability import uncertainty as unc
from alloc.controllability.requirements import Requirements
from alloc.controllability.rms import analyse
from alloc.controllability.uncertainty import (
    MovedCentreAero,
    ScaledAero,
    UncertaintyResult,
    analyse_uncertainty,
    check_uncertain,
    perturbed_plant,
    sample_parameters,
)
from alloc.errors import InputError

EVTOL = load_plant("evtol8")
FAST = Requirements(n_phi=3, n_theta=3, n_beta=(6, 6, 12))


class ConstantAero:
    """An aerodynamic model giving the same six coefficients for every angle."""

    def __init__(self, row: list[float]) -> None:
        self.row = np.array(row, dtype=float)

    def coefficients(self, alpha_rad: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        n = np.size(alpha_rad)
        return np.tile(self.row, (n, 1))


class IntegerAero:
    """A model giving integer coefficients C_F = (1, 2, 3), moments 0."""

    def coefficients(self, alpha_rad: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        return np.tile(np.array([1, 2, 3, 0, 0, 0]), (np.size(alpha_rad), 1))


# ------------------------------------------------------------------------------------------ samples
def test_samples_follow_the_declared_distributions():
    s = sample_parameters(EVTOL, 400, seed=3)
    mass = np.array([x["mass_kg"][0] for x in s])
    assert 23.5 <= mass.min() and mass.max() <= 27.5
    # Latin hypercube: exactly one sample in each of the 400 strata of the uniform mass
    strata = np.floor((mass - 23.5) / 4.0 * 400).astype(int)
    assert sorted(strata) == list(range(400))
    ct = np.array([x["thrust_coefficient"][0] for x in s])
    assert ct.mean() == pytest.approx(0.09, abs=0.0005) and ct.std() == pytest.approx(0.003, rel=0.1)
    a, b = sample_parameters(EVTOL, 5, seed=3), sample_parameters(EVTOL, 5, seed=3)
    assert all(np.array_equal(x[k], y[k]) for x, y in zip(a, b) for k in x)


def test_sample_parameters_checks_and_shapes():
    for n in (0, -3, True, 2.5, "4"):
        with pytest.raises(
            InputError,
            match=rf"n must be a positive number of samples; got {re.escape(repr(n))}",
        ):
            sample_parameters(EVTOL, n)
    with pytest.raises(
        InputError, match=r"sampler must be one of lhs, sobol; got 'halton'"
    ):
        sample_parameters(EVTOL, 4, sampler="halton")
    assert sample_parameters(replace(EVTOL, uncertainty={}), 3) == [{}, {}, {}]
    s = sample_parameters(EVTOL, 8, seed=1, sampler="sobol")
    assert len(s) == 8
    assert {k: v.shape for k, v in s[0].items()} == {
        "mass_kg": (1,),
        "cg_offset_m": (3,),
        "inertia_scale": (1,),
        "thrust_coefficient": (1,),
        "torque_coefficient": (1,),
        "aero_scale": (1,),
    }
    # Sobol with 8 = 2^3 points: exactly one sample in each eighth of every uniform range.
    for name, lo, hi in (
        ("mass_kg", 23.5, 27.5),
        ("inertia_scale", 0.9, 1.1),
        ("aero_scale", 0.8, 1.25),
    ):
        x = np.array([v[name][0] for v in s])
        assert sorted(np.floor((x - lo) / (hi - lo) * 8).astype(int)) == list(
            range(8)
        ), name
    assert np.array_equal(
        np.array([v["cg_offset_m"] for v in s]),
        np.array(
            [
                v["cg_offset_m"]
                for v in sample_parameters(EVTOL, 8, seed=1, sampler="sobol")
            ]
        ),
    )


def test_normal_parameters_are_the_inverse_cdf_of_a_stratified_uniform():
    """Latin hypercube, n = 1000: the thrust coefficient's samples are mean + std Φ^-1(u) with one u in each
    stratum, so their sorted standard scores lie in the strata [Φ^-1(i/n), Φ^-1((i+1)/n)] (the end strata clipped
    at 1e-12)."""
    from scipy.stats import norm

    n = 1000
    s = sample_parameters(EVTOL, n, seed=4)
    z = np.sort([(v["thrust_coefficient"][0] - 0.09) / 0.003 for v in s])
    lo = norm.ppf(np.clip(np.arange(n) / n, 1e-12, 1))
    hi = norm.ppf(np.clip(np.arange(1, n + 1) / n, 0, 1 - 1e-12))
    assert np.all(z >= lo - 1e-9) and np.all(z <= hi + 1e-9)
    assert np.all(np.isfinite(z))


def test_samplers_seeds_and_the_normal_transform():
    """The default seed is 0; a seed repeats its samples, another seed differs; Sobol differs from the Latin
    hypercube; scrambled Sobol keeps off the bounds; a normal parameter ranks its samples like a uniform one drawn
    from the same column (both transforms increase with u)."""

    def col(samples, name):
        return np.array([v[name][0] for v in samples])

    assert np.array_equal(
        col(sample_parameters(EVTOL, 4), "mass_kg"),
        col(sample_parameters(EVTOL, 4, seed=0), "mass_kg"),
    )
    a, b = sample_parameters(EVTOL, 5, seed=3), sample_parameters(EVTOL, 5, seed=3)
    assert np.array_equal(col(a, "mass_kg"), col(b, "mass_kg"))
    assert not np.array_equal(
        col(a, "mass_kg"), col(sample_parameters(EVTOL, 5, seed=4), "mass_kg")
    )
    sob = sample_parameters(EVTOL, 8, seed=1, sampler="sobol")
    assert not np.array_equal(
        col(sob, "mass_kg"), col(sample_parameters(EVTOL, 8, seed=1), "mass_kg")
    )
    assert (
        np.min(col(sob, "mass_kg") - 23.5) > 1e-6
        and np.min(27.5 - col(sob, "mass_kg")) > 1e-6
    )
    normal = replace(
        EVTOL,
        uncertainty={"thrust_coefficient": EVTOL.uncertainty["thrust_coefficient"]},
    )
    uniform = replace(
        EVTOL,
        uncertainty={
            "thrust_coefficient": {
                "distribution": "uniform",
                "low": np.array([0.08]),
                "high": np.array([0.1]),
            }
        },
    )
    z = col(sample_parameters(normal, 50, seed=2), "thrust_coefficient")
    u = col(sample_parameters(uniform, 50, seed=2), "thrust_coefficient")
    assert np.array_equal(np.argsort(z), np.argsort(u))


def test_sample_free_plant_is_refused():
    with pytest.raises(InputError) as info:
        analyse_uncertainty(replace(EVTOL, uncertainty={}), FAST, n_samples=4, seed=0)
    assert_message(info, "plant 'evtol8'", "[uncertainty] table", "nothing to sample")


def test_check_uncertain_messages():
    with pytest.raises(InputError, match=r"plant must be a Plant; got str"):
        check_uncertain("evtol8")
    with pytest.raises(InputError) as info:
        check_uncertain(replace(EVTOL, uncertainty={}))
    assert_message(info, "plant 'evtol8'", "[uncertainty] table", "nothing to sample",
                   "mass_kg, cg_offset_m, inertia_scale, thrust_coefficient, torque_coefficient, aero_scale", "alloc rms")
    check_uncertain(EVTOL)


def test_plant_file_uncertainty_errors(tmp_path):
    text = open("data/plants/evtol8.toml").read().replace('mass_kg = { distribution = "uniform", low = 23.5, high = 27.5 }',
                                                          'mass_kg = { distribution = "beta", low = 23.5, high = 27.5 }')
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=r"uncertainty.mass_kg.distribution must be 'uniform' or 'normal'; got 'beta'"):
        load_plant(path)


# ------------------------------------------------------------- each sample's plant and aerodynamics
def test_scaled_aero_multiplies_every_coefficient():
    model = ScaledAero(ConstantAero([1.0, -2.0, 3.0, 0.5, -0.25, 4.0]), 1.5)
    assert model.scale == 1.5 and isinstance(model.scale, float)
    assert_allclose(
        model.coefficients(np.zeros(2), np.zeros(2)),
        [[1.5, -3.0, 4.5, 0.75, -0.375, 6.0]] * 2,
        rtol=0,
    )


def test_moved_centre_transfers_the_moments_by_hand():
    """C_F = (1, 2, 3), moments 0, CG moved by (0, 0, 0.1) m: offset x C_F = (-0.2, 0.1, 0); divided by
    (span 3.6, chord 0.31, span 3.6) and subtracted: C_l = 0.2 / 3.6, C_m = -0.1 / 0.31, C_n = 0."""
    model = MovedCentreAero(
        ConstantAero([1.0, 2.0, 3.0, 0.0, 0.0, 0.0]), [0.0, 0.0, 0.1], EVTOL.aero
    )
    got = model.coefficients(np.zeros(1), np.zeros(1))
    assert_allclose(
        got, [[1.0, 2.0, 3.0, 0.2 / 3.6, -0.1 / 0.31, 0.0]], rtol=1e-15, atol=1e-17
    )


def test_moved_centre_of_an_integer_model_is_float():
    got = MovedCentreAero(IntegerAero(), [0.0, 0.0, 0.1], EVTOL.aero).coefficients(
        np.zeros(1), np.zeros(1)
    )
    assert got.dtype == np.float64
    assert_allclose(
        got, [[1.0, 2.0, 3.0, 0.2 / 3.6, -0.1 / 0.31, 0.0]], rtol=1e-15, atol=1e-17
    )


def test_cg_offset_moves_moments_exactly():
    off = np.array([0.03, -0.01, 0.02])
    moved = perturbed_plant(EVTOL, {"cg_offset_m": off})
    assert_allclose(moved.rotors[0].position_m, EVTOL.rotors[0].position_m - off)
    alpha, beta = np.radians(np.linspace(-170, 170, 25)), np.radians(np.linspace(-80, 80, 25))
    assert_allclose(MovedCentreAero(BuildUpModel(EVTOL), off, EVTOL.aero).coefficients(alpha, beta), BuildUpModel(moved).coefficients(alpha, beta), atol=1e-14)


def test_perturbed_plant_applies_each_parameter_by_hand():
    off = np.array([0.1, -0.2, 0.05])
    p = perturbed_plant(
        EVTOL,
        {
            "mass_kg": np.array([26.0]),
            "inertia_scale": np.array([1.1]),
            "thrust_coefficient": np.array([0.095]),
            "torque_coefficient": np.array([0.004]),
            "cg_offset_m": off,
        },
    )
    assert (
        p.mass_kg == 26.0
        and p.thrust_coefficient == 0.095
        and p.torque_coefficient == 0.004
    )
    assert_allclose(p.inertia_kg_m2, 1.1 * EVTOL.inertia_kg_m2, rtol=1e-15)
    for r, r0 in zip(p.rotors, EVTOL.rotors):
        assert_allclose(r.position_m, r0.position_m - off, rtol=0, atol=1e-16)
    a, a0 = p.aero, EVTOL.aero
    assert (a.area_m2, a.span_m, a.chord_m) == (a0.area_m2, a0.span_m, a0.chord_m)
    for s, s0 in (
        (a.wing, a0.wing),
        (a.horizontal_tail, a0.horizontal_tail),
        (a.vertical_tail, a0.vertical_tail),
    ):
        assert (s.area_m2, s.span_m, s.chord_m) == (s0.area_m2, s0.span_m, s0.chord_m)
        assert_allclose(s.position_m, s0.position_m - off, atol=1e-16)
    for b, b0 in zip((a.fuselage, *a.booms), (a0.fuselage, *a0.booms)):
        assert (b.length_m, b.diameter_m) == (b0.length_m, b0.diameter_m)
        assert_allclose(b.position_m, b0.position_m - off, atol=1e-16)
    assert len(a.booms) == 2
    # Nothing sampled: the plant as it is; a plant without aerodynamics keeps none.
    assert perturbed_plant(EVTOL, {}) == EVTOL
    bare = replace(EVTOL, aero=None)
    assert perturbed_plant(bare, {"cg_offset_m": off}).aero is None


def test_perturbed_plant_refuses_impossible_samples():
    cases = [
        ({"mass_kg": np.array([0.0])}, ("sampled mass", "positive", "0.0")),
        ({"mass_kg": np.array([-1.0])}, ("sampled mass", "positive", "-1.0")),
        ({"inertia_scale": np.array([0.0])}, ("inertia_scale", "positive", "0.0")),
        ({"thrust_coefficient": np.array([-0.01])}, ("thrust_coefficient", "positive", "-0.01")),
        ({"torque_coefficient": np.array([-1e-4])}, ("torque_coefficient", "not be negative", "-0.0001")),
        ({"aero_scale": np.array([-0.5])}, ("aero_scale", "not be negative", "-0.5")),
    ]
    for sample, parts in cases:
        with pytest.raises(InputError) as info:
            perturbed_plant(EVTOL, sample)
        assert_message(info, *parts)
    # Zero torque and zero aerodynamics are allowed.
    assert (
        perturbed_plant(
            EVTOL, {"torque_coefficient": np.array([0.0])}
        ).torque_coefficient
        == 0.0
    )
    perturbed_plant(EVTOL, {"aero_scale": np.array([0.0])})


def test_light_plants_and_missing_surfaces_are_perturbed():
    """A 0.5 kg sample is a valid mass; a CG offset leaves absent surfaces and bodies absent."""
    from dataclasses import replace as dc_replace

    assert perturbed_plant(EVTOL, {"mass_kg": np.array([0.5])}).mass_kg == 0.5
    bare = replace(
        EVTOL, aero=dc_replace(EVTOL.aero, horizontal_tail=None, fuselage=None)
    )
    p = perturbed_plant(bare, {"cg_offset_m": np.array([0.1, 0.0, 0.0])})
    assert p.aero.horizontal_tail is None and p.aero.fuselage is None
    assert_allclose(
        p.aero.wing.position_m, EVTOL.aero.wing.position_m - [0.1, 0.0, 0.0], atol=1e-16
    )


# ------------------------------------------------------------------------------------- the analysis
def test_uncertainty_metrics_and_convergence():
    res = analyse_uncertainty(EVTOL, FAST, n_samples=16, seed=1, sampler="sobol")
    assert res.margins.shape == (16, 432)
    assert_allclose(res.probability, np.mean(res.margins >= 0, axis=0))
    n, mean, se = res.convergence("min_margin")
    assert mean[-1] == pytest.approx(np.mean(np.min(res.margins, axis=1)))
    assert se[-1] == pytest.approx(np.std(np.min(res.margins, axis=1), ddof=1) / 4.0)
    with pytest.raises(InputError, match=r"sampler must be one of lhs, sobol"):
        analyse_uncertainty(EVTOL, FAST, n_samples=2, sampler="random")


def test_uncertainty_applies_each_sample_to_the_exact_measure():
    """Each sample's exact scales equal an independent analysis of that sample's perturbed plant."""
    res = analyse_uncertainty(EVTOL, FAST, n_samples=6, seed=2)
    assert np.ptp(res.required_scales) > 1e-3  # the samples differ ...
    from alloc.aircraft.trim import default_aero_model
    from alloc.controllability.uncertainty import ScaledAero

    assert {"aero_scale", "cg_offset_m", "mass_kg", "thrust_coefficient"} <= set(res.samples[0])
    for i in (0, 3, 5):  # ... and each is the analysis of its own plant and aerodynamics
        sample = res.samples[i]
        plant = perturbed_plant(EVTOL, sample)
        model = ScaledAero(MovedCentreAero(default_aero_model(EVTOL), sample["cg_offset_m"], plant.aero), sample["aero_scale"][0])
        again = analyse(plant, FAST, aero=model)
        assert res.required_scales[i] == again.exact.required_scale
        assert res.disturbance_scales[i] == again.exact.disturbance_scale
        assert np.array_equal(res.margins[i], again.margin)
    p = res.metric("controllable")
    assert np.array_equal(p, (res.required_scales >= 1).astype(float))
    summary = res.to_dict()
    assert summary["controllable"]["mean"] == pytest.approx(np.mean(p))
    assert summary["required_scale"]["quantiles_5_50_95"][1] == pytest.approx(np.quantile(res.required_scales, 0.5))


def test_each_sample_is_the_analysis_of_its_own_plant_with_the_callers_settings():
    """Sobol, seed 3, untilted rotors, a caller's map: every sample's margins and scales equal an independent
    analysis of its perturbed plant (CG moved, aerodynamics moved and scaled, same tilts); the result records the
    sampler, seed, plant, sorted parameters, requirements and directions; without a map progress counts samples."""
    from alloc.aircraft.trim import default_aero_model
    from alloc.controllability.directions import query_directions
    from alloc.controllability.rms import analyse

    req = FAST.with_(n_phi=2, n_theta=2)
    tilts = np.zeros(8)
    calls: list[int] = []

    def my_map(fn, items):
        items = list(items)
        calls.append(len(items))
        return [fn(x) for x in items]

    res = unc.analyse_uncertainty(
        EVTOL, req, n_samples=4, seed=3, sampler="sobol", tilts=tilts, map=my_map
    )
    assert calls == [4]
    assert (res.sampler, res.seed, res.plant_name, res.n_samples) == (
        "sobol",
        3,
        "evtol8",
        4,
    )
    assert (
        res.parameters == tuple(sorted(EVTOL.uncertainty)) and res.requirements == req
    )
    assert np.array_equal(res.directions, query_directions(req))
    samples = sample_parameters(EVTOL, 4, seed=3, sampler="sobol")
    for i, sample in enumerate(samples):
        assert all(np.array_equal(sample[k], res.samples[i][k]) for k in sample)
        plant = perturbed_plant(EVTOL, sample)
        model = ScaledAero(
            MovedCentreAero(
                default_aero_model(EVTOL), sample["cg_offset_m"], plant.aero
            ),
            sample["aero_scale"][0],
        )
        again = analyse(plant, req, tilts=tilts, aero=model)
        assert np.array_equal(res.margins[i], again.margin)
        assert res.required_scales[i] == again.exact.required_scale
        assert res.disturbance_scales[i] == again.exact.disturbance_scale
    ticks: list[int] = []
    serial = unc.analyse_uncertainty(
        EVTOL,
        req,
        n_samples=4,
        seed=3,
        sampler="sobol",
        tilts=tilts,
        progress=ticks.append,
    )
    assert ticks == [1, 1, 1, 1]
    assert np.array_equal(serial.margins, res.margins)


def test_default_requirements_and_lost_hover_samples():
    """Without requirements the paper's are used (3456 directions); a sample that cannot hover has -inf margins
    along every one of them and zero scales."""
    heavy = replace(
        EVTOL,
        uncertainty={
            "mass_kg": {
                "distribution": "uniform",
                "low": np.array([200.0]),
                "high": np.array([201.0]),
            }
        },
    )
    res = unc.analyse_uncertainty(heavy, n_samples=1, seed=0)
    assert res.requirements == Requirements()
    assert res.margins.shape == (1, 3456) and np.all(res.margins == -np.inf)
    assert res.required_scales.tolist() == [
        0.0
    ] and res.disturbance_scales.tolist() == [0.0]


def one_direction_result(margins: list[float]) -> UncertaintyResult:
    """A result of one query direction, so each sample's min margin is its margin."""
    n = len(margins)
    return UncertaintyResult(
        margins=np.array(margins, float)[:, None],
        directions=np.array([[1.0, 0.0, 0.0]]),
        samples=[{}] * n,
        sampler="sobol",
        seed=7,
        disturbance_scales=np.ones(n),
        required_scales=np.ones(n),
        plant_name="hand",
        parameters=("mass_kg",),
        requirements=None,
    )


def test_quantiles_keep_minus_infinity_of_lost_samples():
    """x = (-inf, -inf, 1, 2, 3): the 5 % and 50 % quantiles by linear interpolation (positions 0.2 and 2) are -inf and 1;
    95 % (position 3.8) is 2.8.  x = (1, 2, 3, 4): positions 0.15, 1.5 and 2.85 give 1.15, 2.5 and 3.85."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # -inf - -inf inside the interpolation is silent
        got = one_direction_result([3.0, -np.inf, 1.0, -np.inf, 2.0]).to_dict()["min_margin"]["quantiles_5_50_95"]
    assert got[0] == -np.inf and got[1] == 1.0
    assert_allclose(got[2], 2.8, rtol=1e-15)
    got = one_direction_result([1.0, 2.0, 3.0, 4.0]).to_dict()["min_margin"]["quantiles_5_50_95"]
    assert_allclose(got, [1.15, 2.5, 3.85], rtol=1e-15)


def test_samples_size_guard(monkeypatch):
    """Past half the available memory the request is refused, naming the samples; other inputs pass untouched."""
    from alloc.runtime import memory

    monkeypatch.setattr(memory, "available_memory", lambda: 1e9)
    with pytest.raises(
        InputError,
        match=r"1,000,000 samples needs about .* GB of memory .*: ask for fewer samples",
    ):
        unc.check_samples_size(FAST, 1_000_000)
    unc.check_samples_size(FAST, 10)
    unc.check_samples_size(FAST, "many")  # left to the sampler's check
    unc.check_samples_size(FAST, True)


def test_analyse_uncertainty_defaults_and_its_memory_guard(monkeypatch):
    """Defaults: 100 samples, seed 0; the report carries the requirements; the memory guard sees the real count and
    the per-sample estimate 8 n_directions + 2000 bytes (432 directions: 5456 bytes)."""
    from alloc.runtime import memory

    req = FAST.with_(n_phi=2, n_theta=2)
    seen: list[int] = []

    def no_analysis(fn, items, map, progress):
        seen.append(len(items))
        return [(np.zeros(req.n_directions), 1.0, 1.0, 0, (np.nan, np.nan)) for _ in items]

    monkeypatch.setattr(unc, "run_map", no_analysis)
    res = unc.analyse_uncertainty(EVTOL, req)
    assert seen == [100] and res.n_samples == 100 and res.seed == 0
    assert all(
        np.array_equal(x["mass_kg"], y["mass_kg"])
        for x, y in zip(res.samples, sample_parameters(EVTOL, 100))
    )
    assert res.to_dict()["requirements"] == req.to_dict()
    monkeypatch.setattr(memory, "available_memory", lambda: 1e9)
    assert FAST.n_directions == 432
    with pytest.raises(InputError) as info:
        unc.analyse_uncertainty(EVTOL, FAST, n_samples=1_000_000)
    assert_message(info, "1,000,000 samples", "5.46 GB", "1e+06 x 5456 bytes", "1 GB available")


# --------------------------------------------------------------------------------------- the result
def hand_result() -> UncertaintyResult:
    """Three samples by two directions, margins and scales chosen by hand."""
    margins = np.array([[0.5, -0.25], [1.0, 0.75], [-np.inf, -np.inf]])
    return UncertaintyResult(
        margins=margins,
        directions=np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
        samples=[{}, {}, {}],
        sampler="sobol",
        seed=7,
        disturbance_scales=np.array([1.5, 2.0, 0.0]),
        required_scales=np.array([0.9, 1.0, 0.0]),
        plant_name="hand",
        parameters=("mass_kg",),
        requirements=None,
    )


def test_probabilities_and_metrics_of_a_hand_result():
    res = hand_result()
    assert res.n_samples == 3
    assert_allclose(res.probability, [2 / 3, 1 / 3], rtol=1e-15)
    assert_allclose(res.probability_error, [np.sqrt(2 / 27)] * 2, rtol=1e-15)
    assert_allclose(
        res.metric("controllable"), [0.0, 1.0, 0.0], rtol=0
    )  # required_scale >= 1
    assert_allclose(res.metric("grid_controllable"), [0.0, 1.0, 0.0], rtol=0)
    assert_allclose(res.metric("failure_percent"), [50.0, 0.0, 100.0], rtol=0)
    assert_allclose(res.metric("required_scale"), [0.9, 1.0, 0.0], rtol=0)
    assert_allclose(res.metric("disturbance_scale"), [1.5, 2.0, 0.0], rtol=0)
    assert_allclose(res.metric("mean_margin")[:2], [0.125, 0.875], rtol=1e-15)
    assert_allclose(res.metric("min_margin")[:2], [-0.25, 0.75], rtol=0)
    with pytest.raises(InputError) as info:
        res.metric("median_margin")
    assert_message(info, "metric 'median_margin'",
                   "mean_margin, min_margin, failure_percent, grid_controllable, required_scale, disturbance_scale, controllable")


def test_summary_of_a_hand_result():
    out = hand_result().to_dict()
    assert list(out) == [
        "n_samples",
        "sampler",
        "seed",
        *unc.METRICS,
        "directions_with_probability_below_1",
        "min_direction_probability",
        "plant",
        "uncertain_parameters",
        "requirements",
        "n_directions",
        "failure_percent_measure",
        "min_direction_probability_wilson_interval",
        "verdicts",
    ]
    assert (out["n_samples"], out["sampler"], out["seed"]) == (3, "sobol", 7)
    # P(controllable) = 1 of 3, with its Wilson interval (z = 2) written out: centre 3/7, half-width (6/7) sqrt(5/27)
    v = out["verdicts"]["controllable"]
    assert (v["successes"], v["decided_samples"], v["undecided_samples"]) == (1, 3, 0) and v["probability"] == 1 / 3
    assert_allclose(v["wilson_interval"], [3 / 7 - 6 / 7 * np.sqrt(5 / 27), 3 / 7 + 6 / 7 * np.sqrt(5 / 27)], rtol=1e-14)
    assert out["verdicts"]["directional_controllable"] is None and out["verdicts"]["n_samples_with_failed_trims"] == 0
    # required_scale (0.9, 1.0, 0.0): mean 19/30, standard error std(ddof=1) / sqrt(3), quantiles by hand.
    r = out["required_scale"]
    assert_allclose(r["mean"], 1.9 / 3, rtol=1e-15)
    assert_allclose(
        r["mc_standard_error"], np.std([0.9, 1.0, 0.0], ddof=1) / np.sqrt(3), rtol=1e-15
    )
    assert_allclose(r["quantiles_5_50_95"], [0.09, 0.9, 0.99], rtol=1e-14)
    # min_margin (-0.25, 0.75, -inf): the mean is -inf, the error over the two finite ones, 5 % and 50 % ...
    m = out["min_margin"]
    assert m["mean"] == -np.inf
    assert_allclose(
        m["mc_standard_error"], np.std([-0.25, 0.75], ddof=1) / np.sqrt(2), rtol=1e-15
    )
    assert m["quantiles_5_50_95"][0] == -np.inf
    assert_allclose(m["quantiles_5_50_95"][1:], [-0.25, 0.65], rtol=1e-14)
    assert out["controllable"]["mean"] == pytest.approx(1 / 3, rel=1e-15)
    assert out["directions_with_probability_below_1"] == 2
    assert out["min_direction_probability"] == pytest.approx(1 / 3, rel=1e-15)
    assert out["plant"] == "hand" and out["uncertain_parameters"] == ["mass_kg"]
    assert out["requirements"] is None and out["n_directions"] == 2
    one = replace(
        hand_result(),
        margins=np.array([[1.0, 2.0]]),
        required_scales=np.array([1.0]),
        disturbance_scales=np.array([1.0]),
    )
    with warnings.catch_warnings():
        warnings.simplefilter(
            "error"
        )  # one sample: no error estimate, and no "degrees of freedom <= 0" warning
        assert one.to_dict()["required_scale"]["mc_standard_error"] is None  # undefined for one sample: null
    assert one.to_dict()["directions_with_probability_below_1"] == 0


def test_npz_of_a_hand_result(tmp_path):
    res = hand_result()
    res.to_npz(tmp_path / "u.npz")
    data = np.load(tmp_path / "u.npz")
    assert sorted(data.files) == sorted(
        [
            "margins",
            "probability",
            "probability_error",
            "directions",
            "required_scales",
            "disturbance_scales",
        ]
    )
    assert np.array_equal(data["margins"], res.margins)
    assert_allclose(data["probability"], [2 / 3, 1 / 3], rtol=1e-15)
    assert_allclose(data["probability_error"], [np.sqrt(2 / 27)] * 2, rtol=1e-15)
    assert np.array_equal(data["required_scales"], [0.9, 1.0, 0.0])
    assert np.array_equal(data["disturbance_scales"], [1.5, 2.0, 0.0])
    assert np.array_equal(data["directions"], np.eye(2, 3))


def test_uncertainty_npz_holds_each_samples_parameter_values(tmp_path):
    """uncertainty.npz keeps the sampled values beside each sample's scales (a sensitivity study needs both)."""
    res = analyse_uncertainty(EVTOL, FAST, n_samples=5, seed=4)
    res.to_npz(tmp_path / "u.npz")
    arrays = np.load(tmp_path / "u.npz")
    assert {f"sample_{p}" for p in EVTOL.uncertainty} <= set(arrays.files)
    assert arrays["sample_cg_offset_m"].shape == (5, 3) and arrays["sample_mass_kg"].shape == (5, 1)
    for i in (0, 4):
        assert np.array_equal(arrays["sample_mass_kg"][i], res.samples[i]["mass_kg"])
    assert np.array_equal(arrays["required_scales"], res.required_scales)


def test_convergence_by_hand():
    """required_scale (0.9, 1.0, 0.0): running means 0.9, 0.95, 19/30; errors 0, 0.05, std(ddof=1)/√3."""
    n, mean, se = hand_result().convergence("required_scale")
    assert n.tolist() == [1, 2, 3]
    assert_allclose(mean, [0.9, 0.95, 1.9 / 3], rtol=1e-15)
    assert_allclose(
        se,
        [0.0, 0.05, np.std([0.9, 1.0, 0.0], ddof=1) / np.sqrt(3)],
        rtol=1e-13,
        atol=1e-16,
    )
    n, mean, se = hand_result().convergence()  # failure_percent (50, 0, 100)
    assert_allclose(mean, [50.0, 25.0, 50.0], rtol=1e-15)
    assert_allclose(se, [0.0, 25.0, 50.0 / np.sqrt(3)], rtol=1e-13)


# -------------------------------------------------------------------------------------- the command
def test_uncertainty_command(tmp_path):
    out = tmp_path / "u"
    assert main(["uncertainty", "--samples", "6", "--executor", "serial", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "uncertainty.json").read_text())
    arrays = np.load(out / "uncertainty.npz")
    assert summary["n_samples"] == 6 and arrays["margins"].shape == (6, 3456)
    assert (out / "uncertainty.png").stat().st_size > 20_000
    assert main(["uncertainty", "--samples", "0", "--out", str(out)]) == 2
