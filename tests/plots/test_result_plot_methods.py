"""Each result's ``.plot()`` draws its own figure: the same pixels as the plots package's draw function of that result."""

from __future__ import annotations

import io

import matplotlib.image as mpimg
import numpy as np
import pytest
from _figure_inputs import _results, uncertainty_result
from matplotlib.figure import Figure, FigureBase


def _pixels(fig: FigureBase) -> np.ndarray:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=60)
    buf.seek(0)
    return mpimg.imread(buf)


def _same_figure(result, method_call, draw_call) -> None:
    """``method_call(fig)`` draws on the given figure, returns it, and gives the pixels of ``draw_call(fig)``."""
    mine, theirs = Figure(figsize=(8, 5)), Figure(figsize=(8, 5))
    assert method_call(mine) is mine and mine.axes, f"{type(result).__name__}.plot drew nothing on the given figure"
    draw_call(theirs)
    np.testing.assert_array_equal(_pixels(mine), _pixels(theirs))
    alone = method_call(None)  # no figure given: a new one (that no pyplot is involved is checked in a fresh process,
    assert isinstance(alone, Figure) and alone.axes  # test_figures_api.py, as another test here may have loaded it)


def test_verify_compare_simulation_and_uncertainty_results_plot_themselves():
    from alloc import plots

    ams, compared, sim, demands, report = _results()
    for figure in ("scale", "time", "error"):
        _same_figure(report, lambda f, figure=figure: report.plot(figure=figure, fig=f),
                     lambda f, figure=figure: plots.draw_verify(report, figure=figure, fig=f))
    _same_figure(compared, lambda f: compared.plot(ams, channels=("p", "q", "r"), fig=f),
                 lambda f: plots.draw_compare(compared, ams, channels=("p", "q", "r"), fig=f))
    _same_figure(sim, lambda f: sim.plot(demands, title="run", fig=f), lambda f: plots.draw_simulation(sim, demands, title="run", fig=f))
    unc = uncertainty_result()
    _same_figure(unc, lambda f: unc.plot(fig=f), lambda f: plots.draw_uncertainty(unc, fig=f))


def test_rms_and_failure_results_plot_themselves(rolling):
    from alloc import plots
    from alloc.aircraft import load_plant
    from alloc.controllability import analyse_failures
    from alloc.controllability.requirements import Requirements

    _same_figure(rolling, lambda f: rolling.plot(fig=f), lambda f: plots.draw_rms_cross_sections(rolling, fig=f))
    failures = analyse_failures(load_plant("quad4"), Requirements(n_beta=(6, 6, 12), n_phi=2, n_theta=2))
    _same_figure(failures, lambda f: failures.plot(title="quad4", fig=f), lambda f: plots.draw_failure_cases(failures, title="quad4", fig=f))


def test_a_design_study_plots_each_of_its_figures():
    from alloc import plots
    from alloc.aircraft import load_plant
    from alloc.controllability.requirements import Requirements
    from alloc.design import DesignProblem, single_variable, sweep
    from alloc.design.study import DesignStudy

    problem = DesignProblem(load_plant("quad4"), Requirements(n_beta=(6, 6, 12)))
    angles, costs, conds = sweep(problem, single_variable(problem.plant), 10.0)
    designs = {"initial": problem.plant.tilts_rad, "single": problem.plant.tilts_rad + np.radians(3.0)}
    study = DesignStudy(problem, "single", 0, designs, {n: problem.point(t) for n, t in designs.items()}, angles, costs, conds, None, (), {})
    for figure in ("sweep", "sections", "cdf"):
        _same_figure(study, lambda f, figure=figure: study.plot(figure=figure, fig=f),
                     lambda f, figure=figure: plots.draw_design_study(study, figure=figure, fig=f))
    with pytest.raises(Exception, match="figure"):
        study.plot(figure="bars")


def test_a_set_plots_itself_with_its_own_channel_names():
    from alloc import plots
    from alloc.runtime.files import load_set

    ams = load_set("admire")
    _same_figure(ams, lambda f: ams.plot(fig=f), lambda f: plots.draw_ams(ams, channels=ams.channels, fig=f))
    named = ams.plot()
    labels = {a.get_xlabel() for a in named.axes} | {a.get_ylabel() for a in named.axes}
    assert ams.channels is not None and any(ams.channels[0] in text for text in labels), labels
