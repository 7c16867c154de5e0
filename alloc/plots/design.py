"""The tilt design figures: the single-angle sweep (figure 11), the sets of each design (figures 8, 12, 14, 15), the margin CDF (figure 13).

Drawn from a :class:`~alloc.design.study.DesignStudy` by
:func:`draw_design_study`, or from the arrays by :func:`draw_design_sweep`,
:func:`draw_design_sections` and :func:`draw_margin_cdf`; the ``plot_*``
functions draw the same and write a PNG.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Literal

import numpy as np

from ..errors import InputError
from ._common import CHANNEL_DISPLAY, closed_curve, figure_or_new, save_figure, single_axes

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure, FigureBase

    from ..design.study import DesignStudy

__all__ = [
    "draw_design_sections",
    "draw_design_study",
    "draw_design_sweep",
    "draw_margin_cdf",
    "plot_design_sections",
    "plot_design_sweep",
    "plot_margin_cdf",
]

#: Colour and line style of the study's designs, the same in every design figure.
DESIGN_STYLES = {"initial": ("C0", "-"), "single": ("C1", "-"), "multi": ("C2", "--")}

_MARK_STYLES = ("o", "*", "s", "D")


def draw_design_sweep(
    angles_deg: np.ndarray,
    cost: np.ndarray,
    condition: np.ndarray,
    condition_limit: float,
    marks: dict[str, tuple[float, float]],
    *,
    title: str,
    value_label: str = "cost J = Σ 1/λ",
    value_symbol: str = "J",
    log: bool = True,
    condition_label: str = "condition number of S B",
    ax: Axes | None = None,
) -> Axes:
    """The objective and the condition-number constraint against the single tilt angle (the paper's figure 11).

    The objective is drawn on ``ax``, the condition number on a twin y axis
    (``ax.twinx()``) on the right, infeasible angles shaded; with marks on a
    log axis an inset shows the designs on a linear axis.

    Parameters
    ----------
    angles_deg : ndarray, shape (n,)
        The single tilt angle [deg].
    cost : ndarray, shape (n,)
        The objective at each angle (NaN where not drawn).
    condition : ndarray, shape (n,)
        The constrained condition number at each angle [-].
    condition_limit : float
        The constraint's limit c̄ (angles above it are shaded infeasible).
    marks : dict of str to (float, float)
        A label (e.g. "initial", "optimum") to (angle [deg], value).
    title : str
        The axes' title.
    value_label, value_symbol : str
        Name the plotted objective (J by default; the exact required scale with ``log=False``).
    log : bool
        Log scale for the objective.
    condition_label : str
        Name of the constrained condition number (cond(S B) by default).
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure with one axes, the legend below it, when
        None; the legend inside a given ``ax``).

    Returns
    -------
    matplotlib.axes.Axes
        The axes of the objective (the condition number's is its twin).
    """
    ax, owned = single_axes(ax, (8, 5.2))
    ax.plot(angles_deg, cost, color="C0", lw=1.8, label=value_label)
    infeasible = condition > condition_limit
    if np.any(infeasible):
        ax.fill_between(angles_deg, np.nanmin(cost) * 0.9, np.nanmax(cost) * 1.1, where=infeasible, color="0.85", step="mid",
                        label=f"cond > {condition_limit:g} (infeasible)")
    for (label, (a, c)), style in zip(marks.items(), _MARK_STYLES):
        ax.plot([a], [c], style, ms=11 if style == "*" else 8, color="C3" if style == "*" else "C1",
                label=f"{label}: φ = {a:.2f}°, {value_symbol} = {c:.4g}")
    ax.set_xlabel("tilt angle φ [°]")
    ax.set_ylabel(value_label + (" (log)" if log else ""))
    if log:
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    if log and marks:
        _sweep_zoom(ax, angles_deg, cost, infeasible, marks)
    ax2 = ax.twinx()
    ax2.plot(angles_deg, condition, color="C2", lw=1.4, ls="--", label=condition_label)
    ax2.axhline(condition_limit, color="C2", lw=0.8, ls=":")
    ax2.set_ylabel(condition_label + " (log)", color="C2")
    ax2.set_yscale("log")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    if owned:
        ax.figure.legend(h1 + h2, l1 + l2, fontsize=8, loc="outside lower center", ncol=3)
    else:
        ax2.legend(h1 + h2, l1 + l2, fontsize=8)  # on the twin, drawn over both
    ax.set_title(title, fontsize=11)
    return ax


def _sweep_zoom(ax: Axes, angles_deg: np.ndarray, cost: np.ndarray, infeasible: np.ndarray,
                marks: dict[str, tuple[float, float]]) -> None:
    """An inset on a linear axis around the marked designs: on the log axis a spike (hover nearly lost) flattens
    the minimum out of sight."""
    marked = np.array([a for a, _ in marks.values()], dtype=float)
    lo, hi = float(np.min(marked)) - 6.0, float(np.max(marked)) + 6.0
    window = (angles_deg >= lo) & (angles_deg <= hi) & np.isfinite(cost)
    if np.count_nonzero(window) < 3:
        return
    y = cost[window]
    top = min(float(np.max(y)), float(np.min(y)) + 4.0 * max(float(np.ptp([c for _, c in marks.values()])), 1e-9 * abs(float(np.min(y)))))
    inset = ax.inset_axes([0.40, 0.52, 0.36, 0.40])
    inset.plot(angles_deg[window], y, color="C0", lw=1.4)
    shade = window & infeasible
    if np.any(shade):
        inset.fill_between(angles_deg, float(np.min(y)), top, where=shade, color="0.85", step="mid")
    for (_, (a, c)), style in zip(marks.items(), _MARK_STYLES):
        inset.plot([a], [c], style, ms=9 if style == "*" else 6, color="C3" if style == "*" else "C1")
    pad = 0.05 * (top - float(np.min(y)))
    inset.set_ylim(float(np.min(y)) - pad, top + pad)
    inset.set_xlim(lo, hi)
    inset.tick_params(labelsize=7)
    inset.set_title("near the designs (linear)", fontsize=8)
    inset.grid(alpha=0.3)


def draw_design_sections(sections: list[dict[str, object]], *, title: str, fig: FigureBase | None = None) -> FigureBase:
    """RMS and the AMS of several designs in each channel-pair plane (the paper's figures 8, 12, 14, 15).

    Parameters
    ----------
    sections : list of dict
        From :func:`alloc.design.design_sections`: per channel pair, ``pair``
        (two channel names), ``directions`` (n, 2), ``a_required`` (n,) and
        ``a_attainable`` {design name: (n,)}, distances from hover in SI
        channel units (drawn in degrees for angular accelerations).
    title : str
        The figure's title.
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to add the panels (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.
    """
    from matplotlib.ticker import MaxNLocator

    n = len(sections)
    rows, cols = (2, 3) if n > 3 else (1, n)
    fig = figure_or_new(fig, (4.8 * cols, 4.4 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, sec in zip(axes.flat, sections):
        ci, cj = sec["pair"]
        (li, fi), (lj, fj) = CHANNEL_DISPLAY[ci], CHANNEL_DISPLAY[cj]
        f = np.array([fi, fj])
        d = np.asarray(sec["directions"])
        req = closed_curve(sec["a_required"], d, f)
        ax.fill(req[:, 0], req[:, 1], color="tab:red", alpha=0.25, lw=0)
        ax.plot(req[:, 0], req[:, 1], color="tab:red", lw=1.6, label="RMS")
        for i, (name, a) in enumerate(sec["a_attainable"].items()):
            colour, ls = DESIGN_STYLES.get(name, (f"C{i + 3}", "-"))
            pts = closed_curve(a, d, f)
            ax.plot(pts[:, 0], pts[:, 1], color=colour, ls=ls, lw=1.5, label=f"AMS {name}")
        ax.axhline(0, color="0.7", lw=0.6)
        ax.axvline(0, color="0.7", lw=0.6)
        ax.set_xlabel(li)
        ax.set_ylabel(lj)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=5))  # five-digit tick labels (quad4's °/s²) must not overlap
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    return fig


def draw_margin_cdf(factors: dict[str, np.ndarray], *, title: str, ax: Axes | None = None) -> Axes:
    """Cumulative distribution of the margin factors λ_i of all RMS vertices (the paper's figure 13).

    Parameters
    ----------
    factors : dict of str to ndarray, shape (n,)
        Design name to its margin factors a_AMS / a_RMS [-], one per RMS vertex.
    title : str
        The axes' title.
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure with one axes when None).

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on.
    """
    ax, _ = single_axes(ax, (7.5, 4.5))
    for i, (name, lam) in enumerate(factors.items()):
        x = np.sort(np.asarray(lam))
        y = np.arange(1, x.size + 1) / x.size
        colour, ls = DESIGN_STYLES.get(name, (f"C{i + 3}", "-"))
        ax.step(x, y, where="post", color=colour, ls=ls, lw=1.6,
                label=f"{name}: min {x[0]:.2f}, median {np.median(x):.2f}, max {x[-1]:.2f}")
    ax.axvline(1.0, color="0.4", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlabel("margin factor λ = a_AMS / a_RMS (log; λ < 1: RMS vertex outside the AMS)")
    ax.set_ylabel("fraction of RMS vertices")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title, fontsize=11)
    return ax


def draw_design_study(
    study: DesignStudy,
    *,
    figure: Literal["sweep", "sections", "cdf"] = "sweep",
    title: str | None = None,
    fig: FigureBase | None = None,
) -> FigureBase:
    """One of the three figures of a design study, as ``alloc optimize`` draws it.

    ``"sweep"``: :func:`draw_design_sweep` of the study's dense sweep (the
    objective, or the exact required scale when that is the objective; the
    infeasible angles' costs left out) with the initial design and the
    single-angle optimum marked; ``"sections"``: :func:`draw_design_sections`
    of every design; ``"cdf"``: :func:`draw_margin_cdf` of every design.

    Parameters
    ----------
    study : DesignStudy
        Read through its public attributes: ``problem`` (``objective``,
        ``condition_definition``, ``condition_limit``, ``margin_factors``),
        ``designs``, ``points`` (``objective_value``), ``sweep_deg``,
        ``sweep_cost`` and ``sweep_condition``.
    figure : {"sweep", "sections", "cdf"}
        Which figure.
    title : str, optional
        Default: the plant's name and what is drawn.
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.

    Raises
    ------
    InputError
        If ``figure`` is none of the three.
    """
    from ..design import INFEASIBLE_COST, describe_objective, design_sections

    if figure not in ("sweep", "sections", "cdf"):
        raise InputError(f"figure must be 'sweep', 'sections' or 'cdf'; got {figure!r}")
    problem, designs = study.problem, study.designs
    name = problem.plant.name
    if figure == "sections":
        return draw_design_sections(design_sections(problem, designs), fig=fig,
                                    title=title or f"{name}: RMS and the AMS of each design ({', '.join(problem.channels)})")
    ax = None if fig is None else fig.subplots()
    if figure == "cdf":
        factors = {design: problem.margin_factors(t) for design, t in designs.items()}
        ax = draw_margin_cdf(factors, ax=ax, title=title or f"{name}: margin factors of all "
                             f"{problem.directions.shape[0]:,} RMS vertices")
        return ax.figure if fig is None else fig
    by_scale = problem.objective == "required_scale"
    points = study.points
    marks = {"initial": (float(np.degrees(abs(designs["initial"][0]))), points["initial"].objective_value)}
    if "single" in designs:
        marks["optimum"] = (float(np.degrees(abs(designs["single"][0]))), points["single"].objective_value)
    marks = {k: (a, (-v if by_scale else (np.nan if v >= INFEASIBLE_COST else v))) for k, (a, v) in marks.items()}
    values = -study.sweep_cost if by_scale else np.where(study.sweep_cost >= INFEASIBLE_COST, np.nan, study.sweep_cost)
    cond_label = "cond(S B)" if problem.condition_definition == "scaled" else "cond(B thrust/moment)"
    labels = ({"value_label": "required scale s (exact, maximised)", "value_symbol": "s", "log": False} if by_scale
              else {"value_label": describe_objective(problem).objective})
    ax = draw_design_sweep(study.sweep_deg, values, study.sweep_condition, problem.condition_limit, marks, ax=ax,
                           title=title or f"{name}: objective and constraint against the single tilt angle",
                           condition_label=cond_label, **labels)
    return ax.figure if fig is None else fig


def plot_design_sweep(
    angles_deg: np.ndarray,
    cost: np.ndarray,
    condition: np.ndarray,
    condition_limit: float,
    marks: dict[str, tuple[float, float]],
    path: str | os.PathLike[str],
    *,
    title: str,
    value_label: str = "cost J = Σ 1/λ",
    value_symbol: str = "J",
    log: bool = True,
    condition_label: str = "condition number of S B",
) -> Figure:
    """Write :func:`draw_design_sweep` on a figure of its own as a PNG.

    Parameters
    ----------
    angles_deg, cost, condition, condition_limit, marks
        As :func:`draw_design_sweep`.
    path : path-like
        The PNG to write.
    title : str
        The axes' title.
    value_label, value_symbol, log, condition_label
        As :func:`draw_design_sweep`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_design_sweep(angles_deg, cost, condition, condition_limit, marks, title=title, value_label=value_label,
                            value_symbol=value_symbol, log=log, condition_label=condition_label).figure
    save_figure(fig, path)
    return fig


def plot_design_sections(sections: list[dict[str, object]], path: str | os.PathLike[str], *, title: str) -> Figure:
    """Write :func:`draw_design_sections` as a PNG.

    Parameters
    ----------
    sections : list of dict
        From :func:`alloc.design.design_sections`.
    path : path-like
        The PNG to write.
    title : str
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_design_sections(sections, title=title)
    save_figure(fig, path)
    return fig


def plot_margin_cdf(factors: dict[str, np.ndarray], path: str | os.PathLike[str], *, title: str) -> Figure:
    """Write :func:`draw_margin_cdf` on a figure of its own as a PNG.

    Parameters
    ----------
    factors : dict of str to ndarray, shape (n,)
        Design name to its margin factors [-].
    path : path-like
        The PNG to write.
    title : str
        The axes' title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_margin_cdf(factors, title=title).figure
    save_figure(fig, path)
    return fig
