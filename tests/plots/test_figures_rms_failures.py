"""The RMS sections and the failure figure show their data, from the arrays and from the result objects."""

from __future__ import annotations

import numpy as np
from _figure_checks import LONG, artists, draw, title_inside
from numpy.testing import assert_allclose

from alloc import plots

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
    title_inside(fig)
    renderer = draw(fig)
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


def test_rms_sections_from_the_result_draw_its_sections_and_marks(rolling):
    from alloc.controllability.sections import plane_sections

    fig = plots.draw_rms_cross_sections(rolling)
    sections = plane_sections(rolling)
    assert len([ax for ax in fig.axes if ax.get_xlabel()]) == len(sections)
    ax = fig.axes[0]
    ci, cj = sections[0]["pair"]
    assert ax.get_xlabel() == plots.CHANNEL_DISPLAY[ci][0] and ax.get_ylabel() == plots.CHANNEL_DISPLAY[cj][0]
    ams = next(ln for ln in ax.lines if ln.get_label() == "AMS")
    f = np.array([plots.CHANNEL_DISPLAY[ci][1], plots.CHANNEL_DISPLAY[cj][1]])
    expected = sections[0]["a_attainable"][:, None] * sections[0]["directions"] * f
    assert_allclose(ams.get_xydata()[:-1], expected, rtol=1e-12, atol=1e-12)
    # the searched worst direction, a_RMS d, projected onto the first plane
    wd = rolling.worst_direction
    point = wd.a_required * wd.direction
    marks = [ln for ln in ax.lines if ln.get_label().startswith("searched worst direction")]
    i, j = rolling.channels.index(ci), rolling.channels.index(cj)
    assert_allclose(marks[0].get_xydata()[0], [point[i] * f[0], point[j] * f[1]], rtol=1e-12, atol=1e-12)
    binding = rolling.exact.required_binding
    assert any(ln.get_label() == "binding case (projected)" for ln in ax.lines) == (binding is not None)


def test_rms_sections_from_a_result_refuse_the_array_options(rolling):
    import pytest

    from alloc.errors import InputError

    with pytest.raises(InputError, match="taken from the RMSResult"):
        plots.draw_rms_cross_sections(rolling, channels=rolling.channels)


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
    title_inside(fig)
    draw(fig)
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
    draw(fig)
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


def test_failures_figure_from_the_analysis_draws_its_rows():
    from matplotlib.figure import Figure

    from alloc.aircraft import load_plant
    from alloc.controllability.failures import Failure, analyse_failures
    from alloc.controllability.requirements import Requirements

    plant = load_plant("evtol8")
    analysis = analyse_failures(plant, Requirements(n_phi=2, n_theta=2, n_beta=(4, 4, 8)), failures=[Failure((0,)), Failure((2,))])
    rows = analysis.rows()
    fig = Figure()
    sub = fig.subfigures(1, 1)
    assert plots.draw_failure_cases(analysis, title="cases", fig=sub) is sub
    ax0 = sub.axes[0]
    assert [t.get_text() for t in ax0.get_yticklabels()] == [r["case"] for r in rows[1:]]
    widths = sorted(p.get_width() for p in ax0.patches)
    for r in rows[1:]:
        assert any(abs(w - r["required_scale"]) <= 1e-12 for w in widths), (r["case"], widths)  # each case's bar
    assert artists(ax0) > 0
    nominal = [ln for ln in ax0.lines if ln.get_label().startswith("nominal required scale")]
    assert_allclose(nominal[0].get_xdata(), [rows[0]["required_scale"]] * 2, rtol=1e-12)
    assert sub.get_suptitle() == "cases (nominal: dotted lines)"
