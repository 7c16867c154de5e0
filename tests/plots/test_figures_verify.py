"""The verification figures show their data: checked on the matplotlib objects each function returns.

Every function draws small synthetic data (or a small verification run);
the tests then read the figure: the title inside the figure, per-call
normalisation in the bar heights, tick labels with units, one row per
method, tolerance marks in the method's colour.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from _figure_checks import LONG, artists, draw, overlaps, title_inside
from numpy.testing import assert_allclose

from alloc import plots
from alloc._helpers import format_duration
from alloc.errors import InputError
from alloc.plots.verify import method_colour

# ---------------------------------------------------------------- time units


@pytest.mark.parametrize(
    ("seconds", "text"),
    [(1.7e-3, "1.7 ms"), (28.3e-6, "28.3 µs"), (999.96e-6, "1 ms"), (2.5, "2.5 s"), (850e-9, "850 ns"), (0.0, "0 s"),
     (1e-4, "100 µs"), (12.345, "12.3 s")],
)
def test_format_seconds_picks_the_unit_by_magnitude(seconds, text):
    assert format_duration(seconds) == text


# ---------------------------------------------------------------- verify_time.png


def test_time_histogram_is_normalised_per_method_and_labelled_in_human_units(tmp_path):
    spread = 10.0 ** np.linspace(-0.2, 0.2, 2001)  # symmetric on the log axis: the median is the middle value
    times = {"lp:highs": 1.7e-3 * spread, "hrep": 30e-6 * spread[::4]}  # 2,001 and 501 calls
    path = tmp_path / "verify_time.png"
    fig = plots.plot_time_histogram(times, path, title=LONG)
    assert path.stat().st_size > 0
    title_inside(fig)
    renderer = draw(fig)
    ax = fig.axes[0]
    steps = [p for p in ax.patches if type(p).__name__ == "StepPatch"]
    assert len(steps) == 2
    # each method's bars are the share of its own calls: 2,000 and 500 calls both sum to 100 %
    for step in steps:
        assert_allclose(np.sum(step.get_data().values), 100.0, rtol=1e-12)
    legend = fig.legends[0]
    texts = [t.get_text() for t in legend.get_texts()]
    assert any("median 1.7 ms, 2,001 calls" in t for t in texts), texts
    assert any("median 30 µs, 501 calls" in t for t in texts), texts
    assert not any("e+" in t for t in texts), texts
    # the legend sits outside the axes, not over the bars
    assert not overlaps(legend.get_window_extent(renderer), ax.get_window_extent(renderer))
    ticks = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert ticks and all(t.endswith((" ns", " µs", " ms", " s")) for t in ticks), ticks
    assert {"100 µs", "1 ms"} <= set(ticks), ticks


def test_time_histogram_on_a_given_axes_keeps_its_legend_and_title_there():
    from matplotlib.figure import Figure

    fig = Figure()
    ax, other = fig.subplots(1, 2)
    out = plots.draw_time_histogram({"hrep": np.full(10, 2e-5)}, title="times", ax=ax)
    assert out is ax and artists(ax) > 0 and artists(other) == 0
    assert not fig.legends and fig.get_suptitle() == ""  # the caller's figure keeps its own title and legends
    assert ax.get_legend() is not None and ax.get_title() == "times"


# ---------------------------------------------------------------- verify_error.png


def test_error_figure_gives_every_method_its_own_row_and_tolerance(tmp_path):
    rng = np.random.default_rng(1)
    same = 10.0 ** rng.uniform(-12, -10, 300)
    errors = {
        "hrep": np.where(rng.random(300) < 0.4, 0.0, 10.0 ** rng.uniform(-16, -15, 300)),
        "lp:clarabel": same,
        "cvxpy:CLARABEL": same.copy(),  # identical values: would hide lp:clarabel on one shared axis
    }
    errors["hrep"][3] = np.nan
    tolerances = {"hrep": 1e-9, "lp:clarabel": 1e-6, "cvxpy:CLARABEL": 1e-6}
    path = tmp_path / "verify_error.png"
    fig = plots.plot_error_histogram(errors, tolerances, path, title=LONG)
    assert path.stat().st_size > 0
    title_inside(fig)
    draw(fig)
    ax = fig.axes[0]
    rows_at = {float(y): t.get_text() for y, t in zip(ax.get_yticks(), ax.get_yticklabels())}
    assert [rows_at[y].split("\n")[0] for y in (2.0, 1.0, 0.0)] == ["hrep", "lp:clarabel", "cvxpy:CLARABEL"]  # first on top
    hrep = rows_at[2.0]
    # the failed direction counts as over the tolerance, as in MethodReport.over_tol
    assert "1 failed" in hrep and "1 over tol" in hrep and f"{np.count_nonzero(errors['hrep'] == 0)} of 300 exact (0)" in hrep, hrep
    spans = {}
    for patch in ax.patches:
        values, _edges, baseline = patch.get_data()
        spans[round(float(baseline), 6)] = max(spans.get(round(float(baseline), 6), baseline), float(np.max(values)))
    assert len(spans) == 3  # one strip per method, at its own height
    bottoms = sorted(spans)
    assert all(spans[lo] < hi for lo, hi in itertools.pairwise(bottoms)), spans  # each strip ends below the next one
    for i, name in enumerate(errors):
        colour = method_colour(name, i)
        marks = [ln for ln in ax.lines if list(ln.get_xdata()) == [tolerances[name]] * 2 and ln.get_color() == colour]
        assert len(marks) == 1, name  # the method's tolerance, in its colour
        y0, y1 = marks[0].get_ydata()
        row = 2 - i
        assert row - 0.5 < y0 < y1 < row + 0.5, (name, y0, y1)  # on its own row
    ticks = {t.get_text() for t in ax.get_xticklabels()}
    assert "0" in ticks  # exact agreement has its labelled place on the log axis


# ---------------------------------------------------------------- verify_scale.png


def test_scale_figure_plots_the_relative_difference_on_a_log_axis(tmp_path):
    rng = np.random.default_rng(2)
    ref = rng.uniform(1.0, 30.0, 200)
    err = np.where(np.arange(200) < 50, 0.0, 1e-14)
    scales = {"hrep": ref * (1 + err), "scipy": ref.copy()}
    scales["scipy"][0] = np.nan
    errors = {"hrep": err, "scipy": np.where(np.isfinite(scales["scipy"]), 3e-16, np.nan)}
    path = tmp_path / "verify_scale.png"
    fig = plots.plot_scale_agreement("lp:highs", ref, scales, errors, path, title=LONG, tolerances={"hrep": 1e-9, "scipy": 1e-9})
    assert path.stat().st_size > 0
    title_inside(fig)
    draw(fig)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    lo, hi = ax.get_ylim()
    assert lo < plots.ERROR_FLOOR and hi > 1e-9  # the floor, 1e-14 and the tolerance are all on the axis
    y = ax.collections[0].get_offsets()[:, 1]
    assert_allclose(np.sort(y)[:50], plots.ERROR_FLOOR)  # exact zeros at the stated floor
    assert_allclose(np.sort(y)[50:], 1e-14, rtol=1e-12)
    assert "0" in {t.get_text() for t in ax.get_yticklabels()}
    assert "exact agreement (0) drawn at 1e-17" in fig.get_suptitle()
    tol = [ln for ln in ax.lines if list(ln.get_ydata()) == [1e-9, 1e-9]]
    assert len(tol) == 1 and tol[0].get_color() == method_colour("hrep", 0)
    notes = " ".join(t.get_text() for t in fig.axes[1].texts)
    assert "1 failed" in notes and "exact (0): 0 of 200" in notes, notes


# ---------------------------------------------------------------- from a VerifyReport


@pytest.fixture(scope="module")
def report():
    from conftest import random_ams

    from alloc.rays.verify import verify

    return verify(random_ams(3, 6, 4), n_directions=60, methods=["lp:highs", "hrep", "scipy"], repeats=1, single_calls=20)


def test_draw_verify_draws_what_the_report_holds(report):
    others = [name for name in report.methods if name != report.reference]
    fig = plots.draw_verify(report)
    assert [ax.get_title() for ax in fig.axes[: len(others)]] == others  # one panel per method but the reference
    for ax, name in zip(fig.axes, others):
        err = report.methods[name].rel_err
        shown = ax.collections[0].get_offsets()[:, 1]
        assert_allclose(np.sort(shown), np.sort(np.clip(err[np.isfinite(err)], plots.ERROR_FLOOR, None)), rtol=1e-12)
    assert f"{report.n_directions:,} directions" in fig.get_suptitle()
    fig = plots.draw_verify(report, figure="time")
    steps = [p for p in fig.axes[0].patches if type(p).__name__ == "StepPatch"]
    assert len(steps) == len(report.methods)
    fig = plots.draw_verify(report, figure="error", title="mine")
    assert fig.get_suptitle() == "mine"
    ax = fig.axes[0]
    rows_at = {float(y): t.get_text().split("\n")[0] for y, t in zip(ax.get_yticks(), ax.get_yticklabels())}
    assert [rows_at[y] for y in sorted(rows_at, reverse=True)] == others  # first method on top


def test_draw_verify_on_a_given_figure_and_its_refusals(report):
    from matplotlib.figure import Figure

    fig = Figure()
    left, right = fig.subfigures(1, 2)
    assert plots.draw_verify(report, figure="error", fig=right) is right
    assert not left.axes and len(right.axes) == 1 and artists(right.axes[0]) > 0
    with pytest.raises(InputError, match="figure must be 'scale', 'time' or 'error'; got 'timing'"):
        plots.draw_verify(report, figure="timing")
    from dataclasses import replace

    alone = replace(report, methods={report.reference: report.methods[report.reference]})
    with pytest.raises(InputError, match="needs another method"):
        plots.draw_verify(alone)
