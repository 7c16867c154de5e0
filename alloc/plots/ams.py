"""The attainable moment set as QCAT's ``vview`` draws it: a 3-D view and its exact sections, with allocators' reach."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ._common import figure_or_new, save_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure, FigureBase

    from ..allocation.plane_reach import PlaneReach
    from ..geometry.ams import AttainableMomentSet

__all__ = ["AMS_DPI", "draw_ams", "plot_ams"]

#: Resolution of the set's PNG [dots per inch].
AMS_DPI = 130

#: Line styles that keep equal reached-set outlines apart when they coincide (each drawn over the last).
_REACH_STYLES = [{"ls": "-", "lw": 3.0}, {"ls": "--", "lw": 2.4}, {"ls": ":", "lw": 2.0}, {"ls": "-.", "lw": 1.6},
                 {"ls": (0, (1, 3)), "lw": 1.3}, {"ls": (0, (6, 2, 1, 2)), "lw": 1.0}]


def draw_ams(
    ams: AttainableMomentSet,
    *,
    channels: Sequence[str] | None = None,
    reaches: dict[tuple[int, int], list[PlaneReach]] | None = None,
    title: str | None = None,
    fig: FigureBase | None = None,
) -> FigureBase:
    """Draw the AMS as QCAT's ``vview`` does: a 3-D view (k = 3) and its exact section in every channel-pair plane.

    Parameters
    ----------
    ams : AttainableMomentSet
        The set, with its origin inside it; drawn relative to its origin.
    channels : sequence of str, optional
        Names of the k channels (default: the set's own :attr:`~AttainableMomentSet.channels`, else v1 ... vk).
    reaches : dict, optional
        Per channel pair ``(i, j)``, a list of
        :class:`~alloc.allocation.plane_reach.PlaneReach`: each allocator's met
        demands, drawn filled and outlined in its own colour and line style.
    title : str, optional
        The figure's title (default: k, m and the reach grid).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to add the panels (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.

    Raises
    ------
    InputError
        If ``channels`` has not k names.
    """
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ..geometry.sections import facet_polygons, plane_section

    if channels is None:
        channels = ams.channels
    names = [f"v{i + 1}" for i in range(ams.k)] if channels is None else list(channels)
    if len(names) != ams.k:
        raise InputError(f"channels has {len(names)} names; expected {ams.k}")
    pairs = [(i, j) for i in range(ams.k) for j in range(i + 1, ams.k)]
    n_panels = len(pairs) + (1 if ams.k == 3 else 0)
    cols = min(n_panels, 3 if n_panels != 4 else 2)
    rows = (n_panels + cols - 1) // cols
    fig = figure_or_new(fig, (4.2 * cols, 3.9 * rows))
    panel = 1
    if ams.k == 3:
        ax3 = fig.add_subplot(rows, cols, panel, projection="3d")
        panel += 1
        polys = [p - ams.origin for p in facet_polygons(ams)]
        ax3.add_collection3d(Poly3DCollection(polys, facecolor="0.80", edgecolor="0.35", linewidths=0.4, alpha=0.55))
        corners = ams.vertices - ams.origin
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        ax3.set_xlim(lo[0], hi[0])
        ax3.set_ylim(lo[1], hi[1])
        ax3.set_zlim(lo[2], hi[2])
        ax3.set_box_aspect((1.0, 1.0, 0.8))  # axes scaled to the set's extent along each (not to one scale)
        ax3.scatter([0.0], [0.0], [0.0], color="k", marker="+", s=40)
        ax3.set_xlabel(f"Δ{names[0]}", fontsize=8)
        ax3.set_ylabel(f"Δ{names[1]}", fontsize=8)
        ax3.set_zlabel(f"Δ{names[2]}", fontsize=8)
        ax3.tick_params(labelsize=6)
        ax3.set_title(f"AMS: {ams.n_facets} facets, {len(ams.vertices)} vertices (each axis to its own scale)", fontsize=9)
    legend_items: dict[str, object] = {}
    for i, j in pairs:
        ax = fig.add_subplot(rows, cols, panel)
        panel += 1
        poly = plane_section(ams, i, j)
        closed = np.vstack([poly, poly[:1]])
        ax.fill(closed[:, 0], closed[:, 1], color="0.90", zorder=1)
        (edge,) = ax.plot(closed[:, 0], closed[:, 1], color="0.35", lw=1.0, zorder=2)
        legend_items.setdefault("AMS section (exact)", edge)
        shares = []
        here = (reaches or {}).get((i, j), [])
        # the largest reached set first, so that smaller ones are drawn over it; equal ones keep apart by line style
        order = sorted(range(len(here)), key=lambda n: (-here[n].met_fraction, n))
        for rank, n in enumerate(order):
            reach = here[n]
            colour = f"C{n % 10}"
            met = (reach.met & reach.inside).astype(float)
            if len(here) == 1:
                ax.contourf(reach.s, reach.t, met, levels=[0.5, 1.5], colors=[colour], alpha=0.18, zorder=3)
            style = _REACH_STYLES[rank % len(_REACH_STYLES)]
            ax.contour(reach.s, reach.t, met, levels=[0.5], colors=[colour], zorder=10 + rank,
                       linestyles=style["ls"], linewidths=style["lw"])  # one style per rank, the colour per allocator
            legend_items.setdefault(f"{reach.method} (met demands)", Line2D([], [], color=colour, lw=1.6))
        for reach in here:
            shares.append(f"{reach.method}: {100 * reach.met_fraction:.1f} %")
        if shares:
            ax.text(0.02, 0.98, "share of the section met\n" + "\n".join(shares), transform=ax.transAxes, va="top",
                    ha="left", fontsize=7, bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
        ax.plot([0.0], [0.0], "k+", ms=8, zorder=20)
        ax.margins(0.06)  # each axis to its own scale: the channels' units differ
        ax.set_xlabel(f"Δ{names[i]}")
        ax.set_ylabel(f"Δ{names[j]}")
        ax.set_title(f"section through the origin: {names[i]}–{names[j]}", fontsize=9)
        ax.grid(True, lw=0.3, alpha=0.5)
    if legend_items:
        fig.legend(list(legend_items.values()), list(legend_items), loc="outside lower center",
                   ncol=min(len(legend_items), 3), fontsize=8, frameon=False)
    grid_note = ""
    first = next(iter((reaches or {}).values()), [])
    if first:
        grid_note = f"; reached sets on a {len(first[0].s)} × {len(first[0].t)} grid, met within {first[0].tol:.3g}"
    fig.suptitle(title or f"attainable moment set, k = {ams.k}, m = {ams.m}{grid_note}", fontsize=10)
    return fig


def plot_ams(
    ams: AttainableMomentSet,
    path: str | os.PathLike[str],
    *,
    channels: Sequence[str] | None = None,
    reaches: dict[tuple[int, int], list[PlaneReach]] | None = None,
    title: str | None = None,
) -> Figure:
    """Write :func:`draw_ams` as a PNG.

    Parameters
    ----------
    ams : AttainableMomentSet
        The set, with its origin inside it.
    path : path-like
        PNG file to write.
    channels : sequence of str, optional
        Names of the k channels (default v1 ... vk).
    reaches : dict, optional
        As :func:`draw_ams`.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_ams(ams, channels=channels, reaches=reaches, title=title)
    save_figure(fig, path, dpi=AMS_DPI)
    return fig
