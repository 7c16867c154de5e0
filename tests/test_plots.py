"""The figures of :mod:`alloc.plots` show their data: checked on the matplotlib objects each function returns.

Every function writes a PNG from small synthetic data; the tests then read
the figure it returns (closed in pyplot, still drawable): the title inside
the figure, per-call normalisation in the bar heights, tick labels with units,
one row per method, tolerance marks in the method's colour, bands within
their bounds, the nominal case apart, the zoom inset on a small RMS.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from alloc import plots

LONG = "a deliberately long title — " + " ".join(f"word{i}" for i in range(80))


def _title_inside(fig) -> None:
    """The figure's title lies wholly inside the figure (nothing cut at either end or the top)."""
    renderer = _draw(fig)
    box = fig._suptitle.get_window_extent(renderer)
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width, (box, fig.bbox)
    assert box.y0 >= 0 and box.y1 <= fig.bbox.height, (box, fig.bbox)


def _draw(fig):
    """Draw the (closed) figure again on an Agg canvas, as it was saved; returns the renderer."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


# ---------------------------------------------------------------- time units


@pytest.mark.parametrize(
    ("seconds", "text"),
    [(1.7e-3, "1.7 ms"), (28.3e-6, "28.3 µs"), (999.96e-6, "1 ms"), (2.5, "2.5 s"), (850e-9, "850 ns"), (0.0, "0 s"),
     (1e-4, "100 µs"), (12.345, "12.3 s")],
)
def test_format_seconds_picks_the_unit_by_magnitude(seconds, text):
    assert plots._format_seconds(seconds) == text


# ---------------------------------------------------------------- verify_time.png


def test_time_histogram_is_normalised_per_method_and_labelled_in_human_units(tmp_path):
    spread = 10.0 ** np.linspace(-0.2, 0.2, 2001)  # symmetric on the log axis: the median is the middle value
    times = {"lp:highs": 1.7e-3 * spread, "hrep": 30e-6 * spread[::4]}  # 2,001 and 501 calls
    path = tmp_path / "verify_time.png"
    fig = plots.plot_time_histogram(times, path, title=LONG)
    assert path.stat().st_size > 0
    _title_inside(fig)
    renderer = _draw(fig)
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
    assert not _overlaps(legend.get_window_extent(renderer), ax.get_window_extent(renderer))
    ticks = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert ticks and all(t.endswith((" ns", " µs", " ms", " s")) for t in ticks), ticks
    assert {"100 µs", "1 ms"} <= set(ticks), ticks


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
    _title_inside(fig)
    _draw(fig)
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
        colour = plots._colour(name, i)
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
    _title_inside(fig)
    _draw(fig)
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
    assert len(tol) == 1 and tol[0].get_color() == plots._colour("hrep", 0)
    notes = " ".join(t.get_text() for t in fig.axes[1].texts)
    assert "1 failed" in notes and "exact (0): 0 of 200" in notes, notes


# ---------------------------------------------------------------- failures.png


def _row(case, *, req=0.5, dist=0.7, mn=0.2, mean=0.6, fail=0.0, hover=True):
    return {"case": case, "hover_possible": hover, "hover_violation": 0.0 if hover else 0.25, "required_scale": req,
            "disturbance_scale": dist, "min_margin": mn if hover else None, "mean_margin": mean if hover else None,
            "failure_percent": fail}


def test_failures_figure_puts_nominal_apart_and_adapts_to_no_failure(tmp_path):
    rows = [_row("nominal", req=0.59, mn=0.46, mean=0.73), _row("P1 off", req=0.27, mn=0.06), _row("P3 off", req=0.41, mn=0.18)]
    path = tmp_path / "failures.png"
    fig = plots.plot_failure_cases(rows, path, title=LONG + ", worst first")
    assert path.stat().st_size > 0
    _title_inside(fig)
    _draw(fig)
    assert len(fig.axes) == 2  # no empty "% failing" panel when nothing fails
    ax0, ax = fig.axes
    assert [t.get_text() for t in ax0.get_yticklabels()] == ["P1 off", "P3 off"]  # nominal is not a "worst first" row
    lines = {ln.get_label(): ln for a in fig.axes for ln in a.lines}
    assert_allclose(lines["nominal required scale 0.59"].get_xdata(), [0.59, 0.59])
    assert_allclose(lines["nominal min(m) 0.46"].get_xdata(), [0.46, 0.46])
    assert "clipped" not in ax.get_xlabel()
    assert any("no grid direction has m < 0" in t.get_text() for t in ax.texts)


def test_failures_figure_says_clipped_only_when_a_bar_is_clipped(tmp_path):
    rows = [_row("nominal"), _row("P1+P6 off", hover=False, fail=100.0), _row("P4+P7 off", req=0.0016, mn=-117.0, mean=-8.2, fail=61.0),
            _row("P2+P8 off", req=0.10, mn=-0.5, mean=0.1, fail=30.0)]
    fig = plots.plot_failure_cases(rows, tmp_path / "failures.png", title="t")
    _draw(fig)
    assert len(fig.axes) == 3
    ax = fig.axes[1]
    assert ax.get_xlabel().endswith("clipped at -1")
    written = {t.get_text().strip() for t in ax.texts}
    assert {"-117", "-8.2", "hover lost by 0.25"} <= written, written
    # the two values below -1 are drawn at -1 (and written), -0.5 as it is
    widths = sorted(w for p in ax.patches if hasattr(p, "get_width") and np.isfinite(w := p.get_width()))
    assert_allclose(widths[:3], [-1.0, -1.0, -0.5])

    fig = plots.plot_failure_cases([_row("nominal"), _row("P2+P8 off", mn=-0.5, fail=30.0)], tmp_path / "f2.png", title="t")
    assert "clipped" not in fig.axes[1].get_xlabel()


# ---------------------------------------------------------------- uncertainty.png


def test_wilson_interval_known_values():
    lo, hi = plots._wilson_interval(np.array([0.0, 50.0, 10.0]), np.array([10.0, 100.0, 10.0]))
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
    _title_inside(fig)
    _draw(fig)
    ax_p, ax_f, ax_d = fig.axes[:3]
    lo, hi, poly = _band(ax_p)
    assert 0.0 <= lo and hi <= 1.0
    assert "Wilson" in poly.get_label()
    upper = plots._wilson_interval(np.zeros(1), np.array([25.0]))[1][0]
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


# ---------------------------------------------------------------- rms_sets.png


def _section(pair, a_small: float, a_big: float, n: int = 72):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    d = np.column_stack([np.cos(t), np.sin(t)])
    return {"pair": pair, "directions": d, "a_disturbance": np.full(n, 0.3 * a_small), "a_maneuver": np.full(n, 0.7 * a_small),
            "a_attainable": np.full(n, a_big)}


def test_rms_sections_zoom_on_a_small_rms_with_units(tmp_path):
    big = np.radians(10_000.0)  # AMS radius 10,000 °/s²; RMS radius 100 °/s²
    sections = [_section(("p_dot", "q_dot"), np.radians(100.0), big), _section(("q_dot", "r_dot"), 0.5 * big, big)]
    worst = np.array([0.0, np.radians(60.0), np.radians(60.0), 0.0])
    path = tmp_path / "rms_sets.png"
    fig = plots.plot_rms_cross_sections(sections, path, title=LONG + "\nsecond line", channels=["n_z", "p_dot", "q_dot", "r_dot"],
                                        worst_point=worst)
    assert path.stat().st_size > 0
    _title_inside(fig)
    renderer = _draw(fig)
    small, large = fig.axes[0], fig.axes[1]
    assert small.get_xlabel() == "ṗ [°/s²]" and small.get_ylabel() == "q̇ [°/s²]"
    assert len(small.child_axes) == 1 and not large.child_axes  # only the small RMS gets a zoom
    inset = small.child_axes[0]
    x0, x1 = inset.get_xlim()
    assert -100.0 > x0 > -200.0 and 100.0 < x1 < 200.0  # the RMS (radius 100 °/s²) fills the inset
    assert (small.get_xlim()[1] - small.get_xlim()[0]) > 50 * (x1 - x0)
    assert "zoom" in inset.get_title()
    # the inset does not cover the RMS drawn in the panel (it sits in a corner away from hover)
    hover = small.transData.transform((0.0, 0.0))
    assert not inset.get_window_extent(renderer).contains(*hover)
    fig = plots.plot_rms_cross_sections(sections, tmp_path / "nozoom.png", title="t", zoom=False)
    assert not fig.axes[0].child_axes


def test_matplotlib_is_not_imported_by_alloc_plots_module_import():
    import subprocess
    import sys

    code = "import sys, alloc.plots; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
