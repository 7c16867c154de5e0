"""The failure cases against the nominal plant: containment scales, grid margins, share of failing directions."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from ._common import figure_or_new, save_figure, wrapped_suptitle

if TYPE_CHECKING:
    from matplotlib.figure import Figure, FigureBase

    from ..controllability.failures import FailureAnalysis

__all__ = ["draw_failure_cases", "plot_failure_cases"]


def draw_failure_cases(
    rows: FailureAnalysis | list[dict[str, object]], *, title: str | None = None, fig: FigureBase | None = None
) -> FigureBase:
    """Every failure case in the order given (worst first), against the nominal plant drawn apart as reference lines.

    Panels: the exact scales (required D ⊕ M and disturbance D), the paper's
    grid margins (min and mean of m), and the share of grid directions with
    m < 0.  The ``nominal`` row is not a bar among the cases: its values are
    dotted reference lines in each panel, labelled in the legend.  Margins
    below −1 are clipped at −1 and then written beside their bar (the axis
    label says so only when a bar is clipped).  When no case (nor the nominal
    plant) has a grid direction with m < 0 the third panel is left out and the
    figure says so.

    Parameters
    ----------
    rows : FailureAnalysis or list of dict
        A :class:`~alloc.controllability.failures.FailureAnalysis` (its
        :meth:`~alloc.controllability.failures.FailureAnalysis.rows` are
        drawn), or such rows: the ``nominal`` row (``case == "nominal"``,
        normally first) and one row per case, each with ``case``,
        ``hover_possible``, ``hover_violation``, ``required_scale``,
        ``disturbance_scale``, ``min_margin``, ``mean_margin`` (None when
        hover is lost) and ``failure_percent`` [%].  Cases where hover is
        lost are drawn as red bands labelled with their distance.
    title : str, optional
        Title of the figure (wrapped to fit; " (nominal: dotted lines)" is
        added when there is a nominal row); default names what is drawn.
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to add the panels (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.
    """
    if not isinstance(rows, list | tuple):
        rows = rows.rows()
    title = "rotor failures against the RMS, worst first" if title is None else title
    nominal = next((r for r in rows if r["case"] == "nominal"), None)
    cases = [r for r in rows if r is not nominal]
    n = len(cases)
    failing = any(float(r["failure_percent"]) > 0 for r in rows)
    ratios = [1.3, 2, 1] if failing else [1.3, 2]
    fig = figure_or_new(fig, (4.7 * len(ratios), 0.32 * max(n, 1) + 2.6))
    axes = fig.subplots(1, len(ratios), sharey=True, gridspec_kw={"width_ratios": ratios})
    ax0, ax = axes[0], axes[1]
    y = np.arange(n)
    lost = np.array([not r["hover_possible"] for r in cases], dtype=bool)
    req = np.array([r["required_scale"] for r in cases], dtype=float)
    dist = np.array([r["disturbance_scale"] for r in cases], dtype=float)
    ok = np.nan_to_num(req, nan=0.0) >= 1
    ax0.barh(y - 0.2, req, height=0.38, color=np.where(ok, "tab:green", "tab:red"), label="required scale (D ⊕ M)")
    ax0.barh(y + 0.2, dist, height=0.38, color="tab:gray", alpha=0.7, label="disturbance scale (D)")
    ax0.axvline(1.0, color="k", lw=1.0, ls="--", label="controllable at ≥ 1")
    for i in np.flatnonzero(lost):
        ax0.text(0.02, y[i], f"hover lost by {float(cases[i]['hover_violation']):.3g}", va="center", fontsize=8,
                 transform=ax0.get_yaxis_transform(), bbox={"facecolor": "white", "alpha": 0.8, "lw": 0, "pad": 1})
    for i in np.flatnonzero(~lost):
        ax0.text(req[i], y[i] - 0.2, f" {req[i]:.3g}", va="center", fontsize=7)
    if nominal is not None:
        ax0.axvline(float(nominal["required_scale"]), color="tab:green" if nominal["required_scale"] >= 1 else "tab:red",
                    ls=":", lw=1.8, label=f"nominal required scale {float(nominal['required_scale']):.3g}")
        ax0.axvline(float(nominal["disturbance_scale"]), color="0.35", ls=":", lw=1.8,
                    label=f"nominal disturbance scale {float(nominal['disturbance_scale']):.3g}")
    ax0.set_xlim(left=0)
    ax0.set_xlabel("exact containment scale in the AMS")
    ax0.grid(alpha=0.3, axis="x")
    mins = np.array([r["min_margin"] if r["hover_possible"] and r["min_margin"] is not None else np.nan for r in cases], dtype=float)
    means = np.array([r["mean_margin"] if r["hover_possible"] and r["mean_margin"] is not None else np.nan for r in cases], dtype=float)
    values = np.concatenate([mins, means])
    if nominal is not None:
        values = np.concatenate([values, [float(nominal["min_margin"]), float(nominal["mean_margin"])]])
    lowest = float(np.nanmin(values)) if np.any(np.isfinite(values)) else 0.0
    lo = min(max(-1.0, lowest), 0.0)
    # negative margins in purple: red is the required scale's colour in the first panel and the legend
    negative = mins < 0
    ax.barh(y - 0.2, np.clip(np.where(negative, np.nan, mins), lo, None), height=0.38, color="tab:blue", label="min(m) ≥ 0")
    if np.any(negative):
        ax.barh(y - 0.2, np.clip(np.where(negative, mins, np.nan), lo, None), height=0.38, color="tab:purple", label="min(m) < 0")
    ax.barh(y + 0.2, np.clip(means, lo, None), height=0.38, color="tab:gray", alpha=0.7, label="mean(m)")
    clipped = False
    for offset, v in ((-0.2, mins), (0.2, means)):
        for i in np.flatnonzero(v < lo):
            clipped = True
            ax.text(lo, y[i] + offset, f" {v[i]:.3g}", va="center", fontsize=7, color="white")
    for i in np.flatnonzero(lost):
        ax.text(0.5, y[i], f"hover lost by {float(cases[i]['hover_violation']):.3g}", va="center", ha="center", fontsize=8,
                transform=ax.get_yaxis_transform())
    if nominal is not None:
        ax.axvline(float(nominal["min_margin"]), color="tab:blue", ls=":", lw=1.8, label=f"nominal min(m) {float(nominal['min_margin']):.3g}")
        ax.axvline(float(nominal["mean_margin"]), color="0.35", ls=":", lw=1.8, label=f"nominal mean(m) {float(nominal['mean_margin']):.3g}")
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("grid margin m = (a_AMS − a_RMS)/a_AMS (sampled)" + (f", clipped at {lo:.2g}" if clipped else ""))
    ax.grid(alpha=0.3, axis="x")
    if failing:
        ax2 = axes[2]
        ax2.barh(y, [r["failure_percent"] for r in cases], color="tab:orange",
                 label="directions with m < 0" + (" (hover lost: all)" if np.any(lost) else ""))
        if nominal is not None:
            ax2.axvline(float(nominal["failure_percent"]), color="tab:orange", ls=":", lw=1.8,
                        label=f"nominal {float(nominal['failure_percent']):.3g} %")
        ax2.set_xlabel("grid directions with m < 0 [%]")
        ax2.set_xlim(0, 100)
        ax2.grid(alpha=0.3, axis="x")
    else:
        ax.text(0.98, 1.0, "no grid direction has m < 0, in any case or nominal", transform=ax.transAxes, ha="right",
                va="bottom", fontsize=8)
    for a in axes:
        for i in np.flatnonzero(lost):
            a.axhspan(y[i] - 0.4, y[i] + 0.4, color="tab:red", alpha=0.25, lw=0, zorder=0)
    ax0.set_yticks(y, [str(r["case"]) for r in cases], fontsize=8)
    ax0.set_ylim(max(n, 1) - 0.5, -0.5)  # worst (first) at the top
    handles, labels = [], []
    for a in axes:
        for h, lab in zip(*a.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    wrapped_suptitle(fig, title + ("" if nominal is None else " (nominal: dotted lines)"))
    return fig


def plot_failure_cases(rows: list[dict[str, object]], path: str | os.PathLike[str], *, title: str) -> Figure:
    """Write :func:`draw_failure_cases` as a PNG.

    Parameters
    ----------
    rows : list of dict or FailureAnalysis
        As :func:`draw_failure_cases`.
    path : path-like
        The PNG to write.
    title : str
        Title of the figure (wrapped to fit).

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_failure_cases(rows, title=title)
    save_figure(fig, path)
    return fig
