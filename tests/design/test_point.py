"""A design's figures (``DesignProblem.point``) and their report, each against an independent route.

The margin factors come from one linear program per RMS direction (``lp:highs``,
which shares no code with the facet formulas); the exact containment scales
from the same LP along every disturbance point and every disturbance point plus
maneuver corner (a convex set holds ``s·x`` for all x of a polytope exactly when
it holds it at every vertex); the one-rotor-off J from a new set per failure
case instead of the nominal facets' update.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial import ConvexHull

from alloc import AttainableMomentSet, boundary_scale
from alloc.aircraft import load_plant
from alloc.aircraft.channels import hover_point
from alloc.aircraft.rotors import effectiveness_matrix
from alloc.controllability.failures import failed_limits, failure_combinations
from alloc.controllability.requirements import Requirements
from alloc.design import INFEASIBLE_COST, DesignPoint, DesignProblem, describe_objective, single_variable, sweep
from alloc.design.point import HOVER_LOST_REASON
from alloc.errors import InputError

EVTOL = load_plant("evtol8")
SMALL = Requirements(n_beta=(6, 6, 12))
TINY = Requirements(n_beta=(4, 4, 8))
SIGNS = np.sign(EVTOL.tilts_rad)

#: Every key of DesignPoint.to_dict for a design with hover.
POINT_KEYS = {"angles_deg", "cost", "cost_mean", "cost_hull", "n_vertices", "n_hull_vertices", "objective_value", "feasible",
              "condition_number", "condition_number_scaled", "condition_number_force_moment", "failure_percent", "min_margin",
              "mean_margin", "oei_worst_cost", "oei_mean_cost", "disturbance_scale", "required_scale", "controllable", "unique"}


def _lp_set(problem: DesignProblem, tilts: np.ndarray) -> AttainableMomentSet:
    B = effectiveness_matrix(EVTOL, tilts, problem.channels)
    return AttainableMomentSet(B, EVTOL.u_min, EVTOL.u_max, origin=hover_point(problem.channels))


def test_figures_of_a_design_against_lps_and_new_failure_sets():
    problem = DesignProblem(EVTOL, TINY, failure_objective="mean")
    tilts = np.radians([12.0, -3.0, 7.0, -9.0, -12.0, 3.0, -7.0, 9.0])
    pt = problem.point(tilts)
    ams = _lp_set(problem, tilts)
    a = boundary_scale(ams, problem.directions, method="lp:highs")
    inverse = problem.a_required / a
    ds = problem.design_set
    assert pt.angles_deg == pytest.approx([12.0, -3.0, 7.0, -9.0, -12.0, 3.0, -7.0, 9.0], rel=1e-15)
    assert pt.cost == pytest.approx(np.sum(inverse), rel=1e-9)
    assert pt.cost_mean == pytest.approx(np.mean(inverse), rel=1e-9)
    assert pt.cost_hull == pytest.approx(np.sum(inverse[ds.hull_index]), rel=1e-9)
    assert pt.unique["cost"] == pytest.approx(np.sum(inverse[ds.unique_index]), rel=1e-9)
    m = (a - problem.a_required) / a
    assert pt.min_margin == pytest.approx(np.min(m), rel=1e-9) and pt.mean_margin == pytest.approx(np.mean(m), rel=1e-9)
    assert pt.unique["min_margin"] == pytest.approx(np.min(m[ds.unique_index]), rel=1e-9)
    assert pt.unique["mean_margin"] == pytest.approx(np.mean(m[ds.unique_index]), rel=1e-9)
    assert pt.failure_percent == 0.0 and pt.unique["failure_percent"] == 0.0
    assert (pt.n_vertices, pt.n_hull_vertices, pt.unique["n_vertices"]) == (128, ds.hull_index.size, ds.unique_index.size)
    assert type(pt.n_vertices) is int and type(pt.n_hull_vertices) is int and type(pt.unique["n_vertices"]) is int
    # one-rotor-off J: a new set per case (the point takes the nominal facets' update)
    cases = [problem.nominal_cost(tilts, failed_limits(EVTOL, f)) for f in failure_combinations(EVTOL, 1)]
    assert pt.oei_worst_cost == pytest.approx(max(cases), rel=1e-12)
    assert pt.oei_mean_cost == pytest.approx(np.mean(cases), rel=1e-12)
    assert pt.objective_value == pytest.approx(pt.cost + np.mean(cases), rel=1e-12)
    # exact scales: the LP ray along each disturbance vertex, and along each vertex plus each maneuver corner
    points = ds.disturbance_points[np.linalg.norm(ds.disturbance_points, axis=1) > 0]  # hover itself holds at every scale
    d_scale = np.min(boundary_scale(ams, points, method="lp:highs"))
    corners = np.array(list(itertools.product(*[(-h, h) for h in ds.maneuver])))
    summed = (points[:, None, :] + corners[None]).reshape(-1, 3)
    summed = summed[ConvexHull(summed).vertices]  # the vertices of D ⊕ M (qhull, not the AMS's facets)
    r_scale = np.min(boundary_scale(ams, summed, method="lp:highs"))
    assert pt.disturbance_scale == pytest.approx(d_scale, rel=1e-8)
    assert pt.required_scale == pytest.approx(r_scale, rel=1e-8)
    assert 0 < pt.required_scale < pt.disturbance_scale
    # both condition numbers, the constrained one first
    scaled = np.linalg.cond(effectiveness_matrix(EVTOL, tilts, problem.channels) / ds.scales[:, None])
    assert pt.condition_number == pt.condition_number_scaled == pytest.approx(scaled, rel=1e-12)
    assert pt.feasible is True


def test_a_design_without_hover_has_no_finite_figure():
    """70° tilts: the vertical thrust cannot carry the weight (the AMS is full-dimensional, hover outside it)."""
    problem = DesignProblem(EVTOL, SMALL)
    tilts = np.radians(70.0) * SIGNS
    assert problem.condition_number(tilts) < 100  # not flat
    pt = problem.point(tilts)
    for value in (pt.cost, pt.cost_mean, pt.cost_hull, pt.unique["cost"], pt.oei_worst_cost, pt.oei_mean_cost):
        assert value == math.inf  # the true J: some λ = 0
    assert pt.objective_value == INFEASIBLE_COST  # what the optimizer minimises: its finite penalty
    assert (pt.disturbance_scale, pt.required_scale) == (0.0, 0.0) == problem.scales(tilts)
    assert pt.failure_percent == 100.0 and pt.min_margin == -math.inf and pt.n_vertices == 432 and not pt.feasible
    data = pt.to_dict()
    assert set(data) == POINT_KEYS | {"cost_reason", "oei_reason"}
    assert data["cost"] is data["cost_mean"] is data["cost_hull"] is data["objective_value"] is None
    assert data["oei_worst_cost"] is data["oei_mean_cost"] is None
    assert data["cost_reason"] == HOVER_LOST_REASON
    assert data["oei_reason"] == "a one-rotor-inoperative case loses hover: no finite margin factor"
    assert data["unique"] == {"n_vertices": problem.design_set.unique_index.size, "cost": None, "mean_margin": -math.inf,
                              "min_margin": -math.inf, "failure_percent": 100.0}
    assert data["controllable"] is False
    # the flat set at 90°: the same zeros
    assert problem.scales(np.radians(90.0) * SIGNS) == (0.0, 0.0)
    assert np.all(problem.attainable(tilts) == 0.0) and problem.attainable(tilts, np.eye(3)).shape == (3,)


def test_report_of_a_design_is_every_figure_under_its_own_name():
    problem = DesignProblem(EVTOL, SMALL)
    pt = problem.point(EVTOL.tilts_rad)
    data = pt.to_dict()
    assert set(data) == POINT_KEYS
    for key in POINT_KEYS - {"controllable", "unique"}:
        assert data[key] == getattr(pt, key), key
    assert data["unique"] == pt.unique and type(data["unique"]["n_vertices"]) is int
    assert data["controllable"] is False and pt.required_scale < 1
    # controllable means required_scale >= 1, exactly
    for scale, verdict in ((1.0, True), (1.5, True), (np.nextafter(1.0, 0.0), False)):
        point = DesignPoint([0.0], 1.0, 2.0, 0.0, 0.1, 0.2, required_scale=scale, unique={"n_vertices": 3, "min_margin": -math.inf})
        data = point.to_dict()
        assert data["controllable"] is verdict and data["unique"] == {"n_vertices": 3, "min_margin": -math.inf}
        assert "cost_reason" not in data and "oei_reason" not in data  # oei NaN: not computed, no reason
    # a figure at the penalty or beyond, or not finite, is null
    odd = DesignPoint([0.0], 2e12, 2.0, 0.0, 0.1, 0.2, oei_worst_cost=math.inf, cost_mean=math.nan, cost_hull=INFEASIBLE_COST * (1 - 1e-15))
    data = odd.to_dict()
    assert data["cost"] is None and data["oei_worst_cost"] is None and data["cost_mean"] is None
    assert data["cost_hull"] == INFEASIBLE_COST * (1 - 1e-15) and "oei_reason" in data and "cost_reason" in data


def test_the_objective_description_says_what_is_minimised_and_under_which_limit():
    cases = [
        ({}, "J = sum of 1/lambda over every query vertex, under cond(S B) <= 10"),
        ({"cost_vertices": "hull", "condition_limit": 12.5}, "J = sum of 1/lambda over the RMS hull's vertices, under cond(S B) <= 12.5"),
        ({"condition_definition": "force_moment"}, "J = sum of 1/lambda over every query vertex, under cond(B_force_moment) <= 10"),
        ({"failure_objective": "mean", "failure_weight": 0.25},
         "J = sum of 1/lambda over every query vertex + 0.25 x mean one-rotor-inoperative J, under cond(S B) <= 10"),
        ({"objective": "required_scale"}, "-required_scale (the exact required scale, maximised), under cond(S B) <= 10"),
    ]
    for options, text in cases:
        described = describe_objective(DesignProblem(EVTOL, SMALL, **options))
        assert str(described) == text, options
        # the two fields are the sentence's two halves: what a figure's axis names, and the constraint
        assert text == f"{described.objective}, under {described.constraint}" and ", under" not in described.objective
        assert described.constraint.startswith("cond(") and " <= " in described.constraint


def test_sweep_defaults_to_a_tenth_of_a_degree():
    problem = DesignProblem(EVTOL, SMALL)
    angles, _, _ = sweep(problem, single_variable(EVTOL))
    assert angles.size == 601 and angles[1] - angles[0] == pytest.approx(0.1, rel=1e-12)
    assert_allclose(angles[[0, 150, -1]], [-10.0, 5.0, 50.0], rtol=0, atol=1e-12)


def test_every_figure_refuses_tilts_it_cannot_use():
    """Wrong length or shape, text or a NaN: one InputError naming what was expected and found, before any kernel runs."""
    problem = DesignProblem(EVTOL, TINY, failure_objective="worst")
    nan = EVTOL.tilts_rad.copy()
    nan[2] = np.nan
    entry_points = [problem.cost, problem.nominal_cost, problem.failure_costs, problem.attainable, problem.margin_factors,
                    problem.point, problem.scales, problem.feasible, problem.objective_value, problem.effectiveness,
                    problem.condition_number, lambda t: problem.condition_number(t, "force_moment")]
    for call in entry_points:
        with pytest.raises(InputError, match=r"tilts must be finite; found nan at index \(2\)"):
            call(nan)
        with pytest.raises(InputError, match=r"tilts has length 3; expected 8"):
            call(EVTOL.tilts_rad[:3])
        with pytest.raises(InputError, match=r"tilts must be an array of numbers; got text 'abc'"):
            call("abc")
        with pytest.raises(InputError, match=r"tilts must be 1-D; got shape \(1, 8\)"):
            call(EVTOL.tilts_rad[None, :])
    with pytest.raises(InputError, match=r"found inf at index \(0\)"):
        problem.cost(np.r_[np.inf, EVTOL.tilts_rad[1:]])
    # a valid design is cached; the same bytes in another shape are not mistaken for it
    problem.cost(EVTOL.tilts_rad)
    with pytest.raises(InputError, match=r"tilts must be 1-D; got shape \(2, 4\)"):
        problem.cost(EVTOL.tilts_rad.reshape(2, 4))
    # a list of numbers is taken as it is
    assert problem.cost(list(EVTOL.tilts_rad)) == problem.cost(EVTOL.tilts_rad)


@pytest.mark.parametrize("degrees", [[-58.8, 15.5, 82.5, 39.0, 86.5, 13.4, 87.0, 60.7], [-39.3, -0.4, -1.9, -61.4, -48.7, -87.1, 69.0, -81.6]])
def test_hover_outside_the_first_facet_is_outside(degrees):
    """Two designs whose AMS misses hover most along the first facet of the list: no margin anywhere, as an LP confirms
    (no box-limited u gives hover)."""
    from scipy.optimize import linprog

    problem = DesignProblem(EVTOL, TINY)
    tilts = np.radians(degrees)
    B = effectiveness_matrix(EVTOL, tilts, problem.channels)
    lp = linprog(np.zeros(8), A_eq=B, b_eq=hover_point(problem.channels), bounds=list(zip(EVTOL.u_min, EVTOL.u_max)), method="highs")
    assert lp.status == 2  # infeasible
    assert np.all(problem.attainable(tilts) == 0.0) and np.all(problem.margin_factors(tilts) == 0.0)
    assert problem.nominal_cost(tilts) == INFEASIBLE_COST and problem.scales(tilts) == (0.0, 0.0)


def test_feasible_holds_the_condition_limit_and_extra_constraints_with_their_slack():
    tilts = EVTOL.tilts_rad
    c = DesignProblem(EVTOL, TINY).condition_number(tilts)
    at_limit = DesignProblem(EVTOL, TINY, condition_limit=c, extra_constraints=(lambda t: 0.0,))
    assert at_limit.feasible(tilts, slack=0.0)  # equality is feasible
    below = DesignProblem(EVTOL, TINY, condition_limit=c / 1.25)
    assert below.feasible(tilts, slack=0.25) and not below.feasible(tilts, slack=0.24)
    touching = DesignProblem(EVTOL, TINY, extra_constraints=(lambda t: 1e-3,))
    assert touching.feasible(tilts, slack=1e-3) and not touching.feasible(tilts, slack=0.999e-3)
    assert not touching.feasible(tilts)  # the default slack is 1e-9


def test_the_compiled_cost_serves_two_channels(monkeypatch):
    """A 2-channel design (n_z, ṙ) takes the compiled cost too: neither the numpy facets nor the λ kernel is called, and J is
    the LP route's."""
    from alloc.geometry import kernels, zonotope
    from alloc.geometry import ray_batch as design_module

    if kernels.kernel_backend() != "numba":
        pytest.skip("numba is not installed")
    problem = DesignProblem(EVTOL, TINY, channels=("n_z", "r_dot"))
    tilts = EVTOL.tilts_rad + 0.02
    B = effectiveness_matrix(EVTOL, tilts, problem.channels)
    a = boundary_scale(AttainableMomentSet(B, EVTOL.u_min, EVTOL.u_max, origin=hover_point(problem.channels)), problem.directions,
                       method="lp:highs")
    expected = float(np.sum(problem.a_required / a))

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the λ route was taken")

    monkeypatch.setattr(zonotope, "ray_scale_hrep", refuse)
    monkeypatch.setattr(design_module, "facets_for_rays", refuse)  # the numpy route's facets
    assert problem.nominal_cost(tilts) == pytest.approx(expected, rel=1e-9)


def test_condition_number_names_its_definitions():
    problem = DesignProblem(EVTOL, TINY)
    with pytest.raises(InputError, match=r"definition must be one of scaled, force_moment; got 'svd'"):
        problem.condition_number(EVTOL.tilts_rad, "svd")
    both = problem.condition_numbers(EVTOL.tilts_rad)
    assert set(both) == {"scaled", "force_moment"} and both["scaled"] == problem.condition_number(EVTOL.tilts_rad)


def test_attainable_with_failed_limits_against_an_lp():
    """limits = one rotor off (its ω² fixed at 0): the AMS of the remaining box, along each RMS direction, as an LP gives it."""
    problem = DesignProblem(EVTOL, TINY)
    lo, hi = failed_limits(EVTOL, failure_combinations(EVTOL, 1)[3])
    tilts = EVTOL.tilts_rad
    B = effectiveness_matrix(EVTOL, tilts, problem.channels)
    expected = boundary_scale(AttainableMomentSet(B, lo, hi, origin=hover_point(problem.channels)), problem.directions, method="lp:highs")
    got = problem.attainable(tilts, limits=(lo, hi))
    assert_allclose(got, expected, rtol=1e-9)
    assert np.all(got < problem.attainable(tilts) + 1e-12) and np.any(got < 0.9 * problem.attainable(tilts))


def test_one_rotor_off_costs_of_a_problem_without_a_failure_objective():
    """The point's OEI figures are the eight one-rotor-off J even when the objective has no failure term."""
    problem = DesignProblem(EVTOL, TINY)
    assert problem.failure_cases == []
    tilts = EVTOL.tilts_rad + 0.01
    cases = failure_combinations(EVTOL, 1)
    assert len(cases) == 8
    expected = [problem.nominal_cost(tilts, failed_limits(EVTOL, f)) for f in cases]
    assert_allclose(problem.failure_costs(tilts), expected, rtol=1e-12)
    pt = problem.point(tilts)
    assert pt.oei_worst_cost == pytest.approx(max(expected), rel=1e-12) and pt.oei_mean_cost == pytest.approx(np.mean(expected), rel=1e-12)
