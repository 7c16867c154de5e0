"""The design and uncertainty figures show their data, from the arrays and from the result objects."""

from __future__ import annotations

import numpy as np
import pytest
from _figure_checks import LONG, draw, title_inside
from _figure_inputs import design_inputs, uncertainty_result
from numpy.testing import assert_allclose

from alloc import plots
from alloc.errors import InputError
from alloc.plots.uncertainty import RESULT_METRICS, _wilson_interval

# ---------------------------------------------------------------- optimize_*.png


def test_design_sweep_draws_the_objective_the_marks_and_the_constraint(tmp_path):
    angles, cost, condition, limit, marks = design_inputs()["sweep"]
    fig = plots.plot_design_sweep(angles, cost, condition, limit, marks, tmp_path / "s.png", title="sweep")
    ax, twin = fig.axes[0], next(a for a in fig.axes if a.get_ylabel().startswith("condition number"))
    line = next(ln for ln in ax.lines if ln.get_label() == "cost J = Σ 1/λ")
    assert_allclose(line.get_xydata(), np.column_stack([angles, cost]))
    for label, (a, c) in marks.items():
        mark = next(ln for ln in ax.lines if ln.get_label().startswith(f"{label}: φ = {a:.2f}°"))
        assert_allclose(mark.get_xydata(), [[a, c]])
    assert_allclose(twin.lines[0].get_ydata(), condition)
    shade = next(c for c in ax.collections if c.get_label().startswith("cond > 6"))
    x = shade.get_paths()[0].vertices[:, 0]
    assert x.min() >= angles[condition > limit].min() - 0.5 * (angles[1] - angles[0])  # only where cond > limit
    assert ax.child_axes and ax.child_axes[0].get_title() == "near the designs (linear)"
    assert fig.legends  # its own figure: the legend below the axes


def test_margin_cdf_steps_through_the_sorted_factors():
    factors = design_inputs()["factors"]
    ax = plots.draw_margin_cdf(factors, title="cdf")
    for line, (name, lam) in zip(ax.lines, factors.items()):
        x, y = line.get_xdata(), line.get_ydata()
        assert_allclose(x, np.sort(lam))
        assert_allclose(y, np.arange(1, lam.size + 1) / lam.size)
        assert line.get_label().startswith(f"{name}: min {lam.min():.2f}")
    assert ax.get_xscale() == "log"


@pytest.fixture(scope="module")
def study():
    """A small study on quad4 made by hand from the library's own stages: the sweep at 5°, two designs."""
    from alloc.aircraft import load_plant
    from alloc.controllability.requirements import Requirements
    from alloc.design import DesignProblem, single_variable, sweep
    from alloc.design.study import DesignStudy

    problem = DesignProblem(load_plant("quad4"), Requirements(n_beta=(6, 6, 12)))
    angles, costs, conds = sweep(problem, single_variable(problem.plant), 5.0)
    initial = problem.plant.tilts_rad
    designs = {"initial": initial, "single": initial + np.radians(3.0)}
    points = {name: problem.point(t) for name, t in designs.items()}
    return DesignStudy(problem, "single", 0, designs, points, angles, costs, conds, None, (), {})


def test_design_study_figures_draw_what_the_study_holds(study):
    from alloc.design import INFEASIBLE_COST, design_sections

    fig = plots.draw_design_study(study)
    ax = fig.axes[0]
    cost = np.where(study.sweep_cost >= INFEASIBLE_COST, np.nan, study.sweep_cost)
    assert_allclose(ax.lines[0].get_ydata(), cost)
    marked = {ln.get_label().split(":")[0]: ln.get_xydata()[0] for ln in ax.lines[1:] if ":" in ln.get_label()}
    assert_allclose(marked["initial"], [0.0, study.points["initial"].objective_value], rtol=1e-12)
    assert_allclose(marked["optimum"], [3.0, study.points["single"].objective_value], rtol=1e-12)
    assert ax.get_title() == "quad4: objective and constraint against the single tilt angle"

    fig = plots.draw_design_study(study, figure="sections", title="sets")
    sections = design_sections(study.problem, study.designs)
    drawn = [a for a in fig.axes if a.lines]
    assert len(drawn) == len(sections) and fig.get_suptitle() == "sets"
    labels = [ln.get_label() for ln in drawn[0].lines]
    assert {"RMS", "AMS initial", "AMS single"} <= set(labels)

    ax = plots.draw_design_study(study, figure="cdf").axes[0]
    for line, (name, t) in zip(ax.lines, study.designs.items()):
        assert_allclose(line.get_xdata(), np.sort(study.problem.margin_factors(t)), rtol=1e-12, err_msg=name)
    with pytest.raises(InputError, match="figure must be 'sweep', 'sections' or 'cdf'; got 'table'"):
        plots.draw_design_study(study, figure="table")


# ---------------------------------------------------------------- uncertainty.png


def test_wilson_interval_known_values():
    lo, hi = _wilson_interval(np.array([0.0, 50.0, 10.0]), np.array([10.0, 100.0, 10.0]))
    # 0 of 10, z = 2: [0, z²/(n + z²)]; 50 of 100: 0.5 ± 2 sqrt(0.0025 + 0.0001) / 1.04; 10 of 10 mirrors 0 of 10
    assert_allclose(lo, [0.0, 0.5 - 2 * np.sqrt(0.0026) / 1.04, 1 - 4 / 14], rtol=1e-12, atol=1e-15)
    assert_allclose(hi, [4 / 14, 0.5 + 2 * np.sqrt(0.0026) / 1.04, 1.0], rtol=1e-12)


def _convergence(x):
    n = np.arange(1, x.size + 1)
    mean = np.cumsum(x) / n
    var = np.maximum(np.cumsum(x**2) / n - mean**2, 0) * n / np.maximum(n - 1, 1)
    return n, mean, np.sqrt(var / n)


def _band(ax):
    """The y limits of the fill_between band of an axes (its first PolyCollection)."""
    from matplotlib.collections import PolyCollection

    poly = next(c for c in ax.collections if isinstance(c, PolyCollection))
    y = poly.get_paths()[0].vertices[:, 1]
    return float(y.min()), float(y.max()), poly


def test_uncertainty_bands_stay_in_bounds_and_say_what_is_drawn(tmp_path):
    controllable = np.zeros(40)
    controllable[25:] = 1.0  # the first 25 samples all fail: a ±2 SE band would have zero width
    failure = np.zeros(40)
    failure[[10, 30]] = [0.5, 3.0]  # mostly 0 %: mean − 2 SE goes below 0
    probability = np.ones(3456)
    probability[:7] = [0.7, 0.8, 0.9, 0.95, 0.95, 0.975, 0.975]
    path = tmp_path / "uncertainty.png"
    fig = plots.plot_uncertainty(
        {"P(controllable), exact": _convergence(controllable), "mean failure_percent [%]": _convergence(failure)},
        probability, path, title=LONG)
    assert path.stat().st_size > 0
    title_inside(fig)
    draw(fig)
    ax_p, ax_f, ax_d = fig.axes[:3]
    lo, hi, poly = _band(ax_p)
    assert 0.0 <= lo and hi <= 1.0
    assert "Wilson" in poly.get_label()
    upper = _wilson_interval(np.zeros(1), np.array([25.0]))[1][0]
    assert upper > 0.1  # before the first success the interval has width: P ≤ 0.14 at 25 of 25 failing
    lo, hi, _ = _band(ax_f)
    assert lo >= 0.0 and hi <= 100.0
    assert ax_f.get_ylim()[0] >= -3.0 - 1e-12
    hatched = [p for p in ax_f.patches if p.get_hatch()]
    assert len(hatched) == 1 and "all samples equal" in hatched[0].get_label()
    assert "the lowest 100 of 3,456 directions drawn" in ax_d.get_title()
    assert "7 of 3,456 have P(m ≥ 0) < 1" in ax_d.get_title()
    lo, hi, poly = _band(ax_d)
    assert 0.0 <= lo and hi <= 1.0 and "40 samples" in poly.get_label()


def test_uncertainty_from_the_result_draws_its_metrics_and_probabilities():
    res = uncertainty_result()
    fig = plots.draw_uncertainty(res)
    panels = fig.axes[: len(RESULT_METRICS)]
    assert [ax.get_ylabel() for ax in panels] == list(RESULT_METRICS)
    for ax, name in zip(panels, RESULT_METRICS.values()):
        n, mean, _ = res.convergence(name)
        line = next(ln for ln in ax.lines if ln.get_label() == "running mean")
        assert_allclose(line.get_xydata(), np.column_stack([n, mean]), rtol=1e-12, err_msg=name)
    ax_d = fig.axes[len(RESULT_METRICS)]
    assert_allclose(ax_d.lines[0].get_ydata(), np.sort(res.probability))
    assert f"{res.n_samples:,} samples" in _band(ax_d)[2].get_label()
    assert fig.get_suptitle() == "made: 12 lhs samples of mass"
    with pytest.raises(InputError, match="taken from the UncertaintyResult"):
        plots.draw_uncertainty(res, res.probability)
    with pytest.raises(InputError, match="probability is required"):
        plots.draw_uncertainty({"P(x)": _convergence(np.ones(3))})
