"""The configuration study's bookkeeping, its report and its cross-sections, value by value.

The study (:func:`design_study`) is rerun stage by stage through the public
functions it is built from (the sweep, the seeded single-variable, mirror-symmetric
and multi-variable searches), its clock is replaced by a counter so every timing is
an exact number, and its progress stages are recorded.  The cross-sections of the
RMS and of each design's AMS are checked against one linear program per direction
(the ray through the hull of the RMS vertices; the ray through the AMS of B u with
box-limited u), which share no code with the facet formulas the library uses.
"""

from __future__ import annotations

import dataclasses
import re
import types
from typing import Self

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.optimize import linprog

from alloc.aircraft import load_plant
from alloc.aircraft.channels import hover_point
from alloc.aircraft.rotors import effectiveness_matrix
from alloc.controllability.requirements import Requirements
from alloc.controllability.sections import plane_sections
from alloc.design import (
    DEFINITIONS,
    INFEASIBLE_COST,
    DesignProblem,
    describe_objective,
    design_sections,
    design_study,
    infeasibility,
    mirror_symmetric,
    multi_variable,
    optimize_multi,
    optimize_single,
    single_variable,
    sweep,
)
from alloc.design import study as design_module
from alloc.design.point import design_verdicts
from alloc.design.search import MULTI_MAXITER, SINGLE_MAXITER
from alloc.errors import InputError

EVTOL = load_plant("evtol8")
QUAD = load_plant("quad4")
SMALL = Requirements(n_beta=(6, 6, 12))


class _Stages:
    """Records each stage the study opens: description, total, unit, units counted, and how many objective calls came before."""

    def __init__(self, calls: list[int]) -> None:
        self.opened: list[list[object]] = []
        self._calls = calls

    def __call__(self, description: str, total: int, unit: str) -> _Stages:
        self.opened.append([description, total, unit, 0, self._calls[0]])
        return self

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def update(self, n: int = 1) -> None:
        self.opened[-1][3] += n


def _counted(problem: DesignProblem) -> list[int]:
    """Count calls of ``problem.objective_value`` (the instance attribute shadows the method)."""
    calls = [0]
    inner = problem.objective_value

    def counted(tilts: np.ndarray) -> float:
        calls[0] += 1
        return inner(tilts)

    problem.objective_value = counted
    return calls


def _ticking_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the study's clock return 100, 101, 102, ... (one second per reading)."""
    ticks = iter(range(100, 1000))
    monkeypatch.setattr(design_module, "time", types.SimpleNamespace(perf_counter=lambda: float(next(ticks))))


def test_study_of_both_modes_is_its_stages_run_one_by_one(monkeypatch):
    """mode="both": sweep, single optimum, mirror stage seeded by initial and single, multi seeded by mirror and single; exact timings."""
    problem = DesignProblem(EVTOL, SMALL)
    calls = _counted(problem)
    stages = _Stages(calls)
    _ticking_clock(monkeypatch)
    study = design_study(problem, mode="both", seed=3, stages=stages)

    # the clock: one reading before and after each stage, the cost evaluation averaged over 50 calls
    assert study.seconds == {"one_cost_evaluation": 1 / 50, "sweep": 1.0, "single": 1.0, "mirror_symmetric": 1.0, "multi": 1.0}
    # one evaluation loads any compiled kernel, then 50 are timed, all before the sweep opens
    assert stages.opened[0][4] == 51
    descriptions = [(d, total, unit) for d, total, unit, _, _ in stages.opened]
    assert descriptions == [
        ("tilt sweep", 601, "design"),
        ("single-variable optimum (differential evolution)", SINGLE_MAXITER, "generation"),
        ("mirror-symmetric optimum (differential evolution)", MULTI_MAXITER, "generation"),
        ("multi-variable optimum (differential evolution)", MULTI_MAXITER, "generation"),
        ("figures of each design", 3, "design"),
    ]
    counted = [n for _, _, _, n, _ in stages.opened]
    assert counted[0] == 601 and counted[4] == 3
    assert all(1 <= n <= total for n, (_, total, _) in zip(counted[1:4], descriptions[1:4]))

    # every stage again, through the public functions, with the same seed: bit for bit
    del problem.objective_value
    angles, costs, conds = sweep(problem, single_variable(EVTOL), 0.1)
    assert_array_equal(study.sweep_deg, angles)
    assert_array_equal(study.sweep_cost, costs)
    assert_array_equal(study.sweep_condition, conds)
    assert angles[0] == -10.0 and angles[-1] == 50.0 and angles.size == 601
    single = optimize_single(problem, seed=3)
    mirror = mirror_symmetric(EVTOL)
    symmetric = optimize_multi(problem, seed=3, param=mirror, start_tilts=[EVTOL.tilts_rad, single])
    multi = optimize_multi(problem, seed=3, start_tilts=[symmetric, single])
    assert list(study.designs) == ["initial", "single", "multi"]
    assert_array_equal(study.designs["initial"], EVTOL.tilts_rad)
    assert_array_equal(study.designs["single"], single)
    assert_array_equal(study.mirror_symmetric, symmetric)
    assert_array_equal(study.designs["multi"], multi)
    assert study.mirror_names == ("P1/P5", "P2/P6", "P3/P7", "P4/P8")
    assert study.mode == "both" and study.seed == 3 and type(study.seed) is int
    assert study.infeasible == {} and study.feasible
    # each design's figures are its DesignPoint
    assert list(study.points) == ["initial", "single", "multi"]
    for name, tilts in study.designs.items():
        assert study.points[name] == problem.point(tilts), name
    # the multi-variable search is never worse than the stages that seed it
    assert problem.cost(multi) <= problem.cost(symmetric) <= problem.cost(single) <= problem.cost(EVTOL.tilts_rad)


def test_study_modes_single_and_multi_run_only_their_stages(monkeypatch):
    """mode="single" has no mirror stage; mode="multi" seeds its mirror stage with the initial design alone."""
    problem = DesignProblem(EVTOL, SMALL)
    stages = _Stages([0])
    _ticking_clock(monkeypatch)
    alone = design_study(problem, mode="single", seed=0, stages=stages)
    assert list(alone.designs) == ["initial", "single"] and list(alone.points) == ["initial", "single"]
    assert alone.mirror_symmetric is None and alone.mirror_names == ()
    assert alone.seconds == {"one_cost_evaluation": 1 / 50, "sweep": 1.0, "single": 1.0}
    assert [d for d, *_ in stages.opened] == ["tilt sweep", "single-variable optimum (differential evolution)", "figures of each design"]
    assert stages.opened[-1][1:4] == [2, "design", 2]
    assert_array_equal(alone.designs["single"], optimize_single(problem, seed=0))

    multi = design_study(problem, mode="multi", seed=0)
    assert list(multi.designs) == ["initial", "multi"] and "single" not in multi.points
    symmetric = optimize_multi(problem, seed=0, param=mirror_symmetric(EVTOL), start_tilts=[EVTOL.tilts_rad])
    assert_array_equal(multi.mirror_symmetric, symmetric)
    assert_array_equal(multi.designs["multi"], optimize_multi(problem, seed=0, start_tilts=[symmetric]))
    assert set(multi.seconds) == {"one_cost_evaluation", "sweep", "mirror_symmetric", "multi"}


def test_study_refuses_a_mode_or_seed_it_cannot_run():
    problem = DesignProblem(QUAD, SMALL)
    with pytest.raises(InputError, match=r"mode must be one of single, multi, both; got 'all'"):
        design_study(problem, mode="all")
    for seed in (True, -1, 1.5, "0"):
        with pytest.raises(InputError, match=rf"seed must be a non-negative integer; got {re.escape(repr(seed))}"):
            design_study(problem, mode="single", seed=seed)
    # numpy integers are integers; the study keeps a Python int
    study = design_study(problem, mode="single", seed=np.int64(2))
    assert study.seed == 2 and type(study.seed) is int


def test_a_stage_held_back_by_an_extra_constraint_says_which():
    """An extra constraint no design meets: the stage is left out of designs and points, named with the constraint's value."""
    problem = DesignProblem(EVTOL, SMALL, extra_constraints=(lambda t: 0.0, lambda t: 0.25))
    study = design_study(problem, mode="single", seed=0)
    assert study.infeasible == {"single": "no feasible design: extra constraint 1 = 0.25 > 0"}
    assert not study.feasible and list(study.designs) == ["initial"] and list(study.points) == ["initial"]
    data = study.to_dict()
    assert data["single"] is None and data["infeasible"] == study.infeasible and data["feasible"] is False
    assert "multi" not in data and "mirror_symmetric" not in data


def test_infeasibility_names_each_violated_constraint_at_its_threshold():
    tilts = EVTOL.tilts_rad
    # each constraint reads the tilts it is given: 1e-9 (at the threshold), 2e-9 (over it), -1 (met)
    problem = DesignProblem(EVTOL, SMALL, condition_limit=4.0,
                            extra_constraints=(lambda t: 1e-9 + abs(t[0] - tilts[0]), lambda t: 2e-9 * t[0] / tilts[0], lambda t: -1.0))
    c = problem.condition_number(tilts)
    assert 4.0 < c < 5.0
    assert infeasibility(problem, tilts) == f"no feasible design: cond(S B) = {c:.4g} > limit 4 at the best design found; extra constraint 1 = 2e-09 > 0"
    # a condition number within the relative slack 1e-9 of the limit is not a violation
    at_limit = DesignProblem(EVTOL, SMALL, condition_limit=c / (1 + 0.5e-9))
    assert infeasibility(at_limit, tilts) == "no feasible design: hover is not attainable at the best design found"
    # a condition number exactly at limit x (1 + 1e-9) is not a violation either
    limit = c / (1 + 1e-9)
    for _ in range(8):  # a few ulps from the quotient
        if limit * (1 + 1e-9) == c:
            break
        limit = np.nextafter(limit, np.inf if limit * (1 + 1e-9) < c else 0.0)
    assert limit * (1 + 1e-9) == c
    assert infeasibility(DesignProblem(EVTOL, SMALL, condition_limit=limit), tilts).endswith("hover is not attainable at the best design found")
    over = DesignProblem(EVTOL, SMALL, condition_limit=c / (1 + 2e-9))
    assert infeasibility(over, tilts).startswith(f"no feasible design: cond(S B) = {c:.4g} > limit ")
    force = DesignProblem(EVTOL, SMALL, condition_definition="force_moment", condition_limit=1.5)
    cf = force.condition_number(tilts)
    assert infeasibility(force, tilts) == f"no feasible design: cond(B_force_moment) = {cf:.4g} > limit 1.5 at the best design found"


def test_study_report_carries_every_setting_and_figure():
    """DesignStudy.to_dict: every key, each from the study's settings and figures; inf sweep costs are null."""
    problem = DesignProblem(EVTOL, SMALL, failure_objective="mean", failure_weight=0.5, cost_vertices="hull")
    study = design_study(problem, mode="single", seed=1)
    data = study.to_dict()
    assert set(data) == {"plant", "channels", "rms_source", "rms", "n_rms_directions", "objective", "cost_vertices",
                         "failure_objective", "failure_weight", "direction_kind", "condition_limit", "condition_constrained",
                         "seed", "requirements", "sweep_deg", "sweep_cost", "sweep_condition", "feasible", "infeasible",
                         "initial", "single", "searches", "timings", "definitions"}
    assert data["plant"] == "evtol8" and data["channels"] == ["n_z", "p_dot", "r_dot"] and data["rms_source"] == "projection"
    assert data["rms"] == problem.design_set.to_dict() and data["n_rms_directions"] == 432
    assert data["objective"] == "cost" and data["cost_vertices"] == "hull"
    assert data["failure_objective"] == "mean" and data["failure_weight"] == 0.5
    assert data["direction_kind"] == SMALL.directions and data["condition_limit"] == 10.0
    assert data["condition_constrained"] == "scaled" and data["seed"] == 1
    assert data["requirements"] == problem.requirements.to_dict()
    assert_array_equal(data["sweep_deg"], study.sweep_deg)
    assert_array_equal(data["sweep_condition"], study.sweep_condition)
    assert data["sweep_cost"] == [float(v) for v in study.sweep_cost] and all(type(v) is float for v in data["sweep_cost"])
    assert data["feasible"] is True and data["infeasible"] == {}
    for name in ("initial", "single"):  # each design's figures, and its three verdicts computed from them
        assert data[name] == study.points[name].to_dict() | {"verdicts": study.verdicts[name]}
        assert study.verdicts[name] == design_verdicts(problem, study.designs[name], study.points[name])
    assert data["timings"] == study.seconds and "seconds" not in data
    assert data["definitions"] == DEFINITIONS | {"objective_value": str(describe_objective(problem))}
    assert data["definitions"]["objective_value"] == ("J = sum of 1/lambda over the RMS hull's vertices + 0.5 x mean "
                                                      "one-rotor-inoperative J, under cond(S B) <= 10")


def test_study_report_of_both_modes_and_of_lost_hover(monkeypatch):
    """The mirror stage's figures with its variables; sweep costs of designs without hover are null (required_scale: kept)."""
    problem = DesignProblem(EVTOL, SMALL)
    study = design_study(problem, mode="both", seed=0)
    data = study.to_dict()
    assert data["mirror_symmetric"] == problem.point(study.mirror_symmetric).to_dict() | {"variables": ["P1/P5", "P2/P6", "P3/P7", "P4/P8"]}
    assert data["multi"] == study.points["multi"].to_dict() | {"verdicts": study.verdicts["multi"]}
    # a sweep cost at the optimizer's penalty is null; other costs stay numbers
    lost = dataclasses.replace(study, sweep_cost=np.array([1.0, INFEASIBLE_COST, np.inf]))
    assert lost.to_dict()["sweep_cost"] == [1.0, None, None]
    scale = DesignProblem(EVTOL, SMALL, objective="required_scale")
    negative = dataclasses.replace(study, problem=scale, sweep_cost=np.array([-1.5, 0.0, 2e12]))
    assert negative.to_dict()["sweep_cost"] == [-1.5, 0.0, 2e12]


def _lp_ray_through_hull(vertices: np.ndarray, d: np.ndarray) -> float:
    """max s with s d in conv(vertices): one LP over the convex weights."""
    n = vertices.shape[0]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    a_eq = np.zeros((vertices.shape[1] + 1, n + 1))
    a_eq[:-1, :n], a_eq[:-1, -1] = vertices.T, -d
    a_eq[-1, :n] = 1.0
    b_eq = np.zeros(vertices.shape[1] + 1)
    b_eq[-1] = 1.0
    res = linprog(c, A_eq=a_eq, b_eq=b_eq, bounds=[(0, None)] * n + [(0, None)], method="highs")
    assert res.status == 0
    return float(res.x[-1])


def _lp_ray_through_ams(B: np.ndarray, u_min: np.ndarray, u_max: np.ndarray, hover: np.ndarray, d: np.ndarray) -> float:
    """max s with hover + s d = B u, u_min <= u <= u_max: one LP."""
    m = B.shape[1]
    c = np.zeros(m + 1)
    c[-1] = -1.0
    res = linprog(c, A_eq=np.hstack([B, -d[:, None]]), b_eq=hover, bounds=list(zip(u_min, u_max)) + [(0, None)], method="highs")
    assert res.status == 0
    return float(res.x[-1])


def test_projected_sections_against_one_lp_per_direction():
    """Each channel pair: directions (s_i cos θ, s_j sin θ) normalised; a_required through the RMS vertex hull, a_attainable
    through each design's AMS, both against an LP (rtol 1e-7, HiGHS's tolerance)."""
    problem = DesignProblem(EVTOL, SMALL)
    designs = {"initial": EVTOL.tilts_rad, "tilted": np.radians([20, -20, 20, -20, -20, 20, -20, 20.0])}
    n = 8
    sections = design_sections(problem, designs, n_angles=n)
    assert [s["pair"] for s in sections] == [("n_z", "p_dot"), ("n_z", "r_dot"), ("p_dot", "r_dot")]
    scales = problem.design_set.scales
    theta = 2 * np.pi * np.arange(n) / n
    hover = hover_point(problem.channels)
    vertices = problem.design_set.vertices
    for sec, (i, j) in zip(sections, [(0, 1), (0, 2), (1, 2)]):
        d2 = sec["directions"]
        assert d2.shape == (n, 2) and set(sec["a_attainable"]) == set(designs)
        assert_allclose(np.linalg.norm(d2, axis=1), 1.0, rtol=1e-15)
        assert_allclose(np.arctan2(d2[:, 1] / scales[j], d2[:, 0] / scales[i]) % (2 * np.pi), theta, atol=1e-13)
        for q in range(n):
            d = np.zeros(3)
            d[i], d[j] = d2[q]
            assert sec["a_required"][q] == pytest.approx(_lp_ray_through_hull(vertices, d), rel=1e-7)
            for name, tilts in designs.items():
                B = effectiveness_matrix(EVTOL, tilts, problem.channels)
                expected = _lp_ray_through_ams(B, EVTOL.u_min, EVTOL.u_max, hover, d)
                assert sec["a_attainable"][name][q] == pytest.approx(expected, rel=1e-7), (name, sec["pair"], q)


def test_three_channel_sections_are_the_rms_plane_sections():
    """rms_source="three_channel": the RMS's own plane sections (D + M along each in-plane direction), the AMS by LP."""
    req = Requirements(channels=("n_z", "p_dot", "r_dot"), n_beta=(8, 12))
    problem = DesignProblem(EVTOL, req, rms_source="three_channel")
    n = 6
    sections = design_sections(problem, {"initial": EVTOL.tilts_rad}, n_angles=n)
    reference = plane_sections(problem.rms, n)
    assert [s["pair"] for s in sections] == [s["pair"] for s in reference] == [("n_z", "p_dot"), ("n_z", "r_dot"), ("p_dot", "r_dot")]
    hover = hover_point(problem.channels)
    B = effectiveness_matrix(EVTOL, EVTOL.tilts_rad, problem.channels)
    for sec, ref in zip(sections, reference):
        assert_array_equal(sec["directions"], ref["directions"])
        assert_array_equal(sec["a_required"], ref["a_disturbance"] + ref["a_maneuver"])
        i, j = (problem.channels.index(c) for c in sec["pair"])
        for q in range(n):
            d = np.zeros(3)
            d[i], d[j] = ref["directions"][q]
            assert sec["a_attainable"]["initial"][q] == pytest.approx(_lp_ray_through_ams(B, EVTOL.u_min, EVTOL.u_max, hover, d), rel=1e-7)


def _moved(plant, index: int, dy: float, tilt: float | None = None):
    rotors = list(plant.rotors)
    r = rotors[index]
    rotors[index] = dataclasses.replace(r, position_m=r.position_m + [0.0, dy, 0.0], tilt_rad=r.tilt_rad if tilt is None else tilt)
    return dataclasses.replace(plant, rotors=tuple(rotors))


def test_mirror_pairs_match_within_a_nanometre_and_unpaired_rotors_keep_their_own_variable():
    # P1 moved 2 nm off P5's mirror image: both keep a variable; P2 untilted counts as +1 with P6's sign
    plant = _moved(_moved(EVTOL, 0, 2e-9), 1, 0.0, tilt=0.0)
    param = mirror_symmetric(plant, bounds_deg=(-5.0, 30.0))
    assert param.names == ("P1", "P2/P6", "P3/P7", "P4/P8", "P5")
    expected = np.zeros((8, 5))
    expected[0, 0] = 1.0
    expected[[1, 5], 1] = [1.0, 1.0]
    expected[[2, 6], 2] = [1.0, -1.0]
    expected[[3, 7], 3] = [-1.0, 1.0]
    expected[4, 4] = -1.0
    assert_array_equal(param.pattern, expected)
    assert_array_equal(param.lower_rad, np.radians(np.full(5, -5.0)))
    assert_array_equal(param.upper_rad, np.radians(np.full(5, 30.0)))
    # half a nanometre off still pairs
    near = mirror_symmetric(_moved(EVTOL, 0, 0.5e-9))
    assert near.names == ("P1/P5", "P2/P6", "P3/P7", "P4/P8") and near.n_vars == 4
    assert_array_equal(near.lower_rad, np.radians(np.full(4, -10.0)))
    assert_array_equal(near.upper_rad, np.radians(np.full(4, 50.0)))


def test_mirror_pairs_in_any_rotor_order():
    """Rotors listed pair by pair (P1, P5, P2, P6, ...): each partner already used is skipped, the later pairs still found."""
    order = [0, 4, 1, 5, 2, 6, 3, 7]
    plant = dataclasses.replace(EVTOL, rotors=tuple(EVTOL.rotors[i] for i in order))
    param = mirror_symmetric(plant)
    assert param.names == ("P1/P5", "P2/P6", "P3/P7", "P4/P8")
    expected = np.zeros((8, 4))
    for pair in range(4):
        expected[2 * pair, pair], expected[2 * pair + 1, pair] = np.sign(plant.tilts_rad[2 * pair]), np.sign(plant.tilts_rad[2 * pair + 1])
    assert_array_equal(param.pattern, expected)


def test_study_hands_its_seed_map_and_starts_to_every_search(monkeypatch):
    """The searches replaced by recorders: each gets the study's seed and map; the mirror stage starts from the initial and
    single designs, the multi stage from the mirror and single designs; defaults are mode "both" and seed 0."""
    single_result, mirror_result, multi_result = (np.radians(a) * np.sign(EVTOL.tilts_rad) for a in (9.0, 11.0, 13.0))
    calls: list[dict[str, object]] = []

    def fake_single(problem, *, seed, map, progress, diagnostics=None):
        calls.append({"stage": "single", "seed": seed, "map": map})
        return single_result

    def fake_multi(problem, *, seed, start_tilts, map, progress, param=None, diagnostics=None):
        calls.append({"stage": "multi" if param is None else "mirror", "seed": seed, "map": map, "starts": start_tilts,
                      "names": None if param is None else param.names})
        return multi_result if param is None else mirror_result

    monkeypatch.setattr(design_module, "optimize_single", fake_single)
    monkeypatch.setattr(design_module, "optimize_multi", fake_multi)
    monkeypatch.setattr(design_module, "sweep", lambda problem, param, step, progress: (np.zeros(1), np.zeros(1), np.zeros(1)))
    problem = DesignProblem(EVTOL, SMALL)
    pool = map  # any map-like callable; the recorders only check it is handed on
    study = design_study(problem, seed=7, map=pool)
    assert [c["stage"] for c in calls] == ["single", "mirror", "multi"]
    assert all(c["seed"] == 7 and c["map"] is pool for c in calls)
    assert calls[1]["names"] == ("P1/P5", "P2/P6", "P3/P7", "P4/P8")
    assert_array_equal(np.array(calls[1]["starts"]), np.array([EVTOL.tilts_rad, single_result]))
    assert_array_equal(np.array(calls[2]["starts"]), np.array([mirror_result, single_result]))
    assert_array_equal(study.designs["multi"], multi_result) and study.mode == "both"
    calls.clear()
    default = design_study(problem)
    assert [c["stage"] for c in calls] == ["single", "mirror", "multi"] and all(c["seed"] == 0 and c["map"] is None for c in calls)
    assert default.seed == 0 and default.mode == "both"


def test_a_feasible_optimum_without_hover_is_held_back(monkeypatch):
    """A search that returns a design meeting the condition limit but losing hover (70°): no optimum, and the reason."""
    lost = np.radians(70.0) * np.sign(EVTOL.tilts_rad)
    monkeypatch.setattr(design_module, "optimize_single", lambda problem, *, seed, map, progress, diagnostics=None: lost)
    problem = DesignProblem(EVTOL, SMALL, condition_limit=100.0)
    assert problem.feasible(lost) and np.all(problem.attainable(lost) == 0.0)
    study = design_study(problem, mode="single")
    assert study.infeasible == {"single": "no feasible design: hover is not attainable at the best design found"}
    assert "single" not in study.designs


def test_single_and_multi_variable_parameterisations_of_a_plant_with_an_untilted_rotor():
    plant = _moved(EVTOL, 2, 0.0, tilt=0.0)  # P3 untilted: its sign counts as +1
    signs = np.sign(EVTOL.tilts_rad)
    signs[2] = 1.0
    phi = single_variable(plant, bounds_deg=(-2.0, 30.0))
    assert phi.names == ("phi",) and phi.n_vars == 1
    assert_array_equal(phi.pattern, signs[:, None])
    assert_array_equal(phi.lower_rad, [np.radians(-2.0)]) and assert_array_equal(phi.upper_rad, [np.radians(30.0)])
    multi = multi_variable(plant)
    assert multi.names == tuple(f"phi{i}" for i in range(1, 9))
    assert_array_equal(multi.pattern, np.diag(signs))
    assert_array_equal(multi.lower_rad, np.radians(np.full(8, -10.0)))
    assert_array_equal(multi.upper_rad, np.radians(np.full(8, 50.0)))


def test_sections_default_to_360_directions_per_pair():
    problem = DesignProblem(EVTOL, SMALL)
    sections = design_sections(problem, {"initial": EVTOL.tilts_rad})
    assert len(sections) == 3 and all(s["directions"].shape == (360, 2) and s["a_required"].shape == (360,) for s in sections)
    assert np.all(sections[0]["a_attainable"]["initial"] > 0)
