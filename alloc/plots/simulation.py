"""A rate-limited run: achieved against demanded per channel, and each input inside its moving limits."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ._common import figure_or_new, save_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure, FigureBase

    from ..allocation.rate import SimulationResult

__all__ = ["draw_simulation", "plot_simulation"]


def draw_simulation(
    result: SimulationResult,
    demands: np.ndarray,
    *,
    channels: Sequence[str] | None = None,
    extents: np.ndarray | None = None,
    title: str | None = None,
    fig: FigureBase | None = None,
) -> FigureBase:
    """Draw a rate-limited run: achieved against demanded per channel, and each input inside its moving limits.

    Parameters
    ----------
    result : SimulationResult
        From :func:`alloc.allocation.rate.simulate`; read through ``t``,
        ``u``, ``achieved``, ``status``, ``lower``, ``upper`` and ``method``.
    demands : ndarray, shape (T, k)
        The demanded sequence (relative to the origin, as ``result.achieved``).
    channels : sequence of str, optional
        Names of the k channels (default v1 ... vk).
    extents : ndarray, shape (k,), optional
        The set's reach from the origin along each channel: a channel panel
        spans at least 5 % of it, so rounding noise (1e-16) on a channel not
        demanded is not drawn as a signal.
    title : str, optional
        The figure's title (default: the method and the frames met).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to add the panels (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.

    Raises
    ------
    InputError
        If ``demands`` is not shaped as ``result.achieved`` or ``channels`` has not k names.
    """
    d = np.asarray(demands, dtype=float)
    T, k = result.achieved.shape
    m = result.u.shape[1]
    if d.shape != (T, k):
        raise InputError(f"demands has shape {d.shape}; expected ({T}, {k}) as the result")
    names = [f"v{i + 1}" for i in range(k)] if channels is None else list(channels)
    if len(names) != k:
        raise InputError(f"channels has {len(names)} names; expected {k}")
    per_panel = 4
    input_rows = (m + per_panel - 1) // per_panel
    fig = figure_or_new(fig, (max(3.6 * k, 8.0), 2.6 * (1 + input_rows)))
    grid = fig.add_gridspec(1 + input_rows, k)
    t = result.t
    unmet = result.status != "met"
    for c in range(k):
        ax = fig.add_subplot(grid[0, c])
        ax.plot(t, d[:, c], color="k", ls="--", lw=1.2, label="demanded")
        ax.plot(t, result.achieved[:, c], color="C3", lw=1.4, label="achieved")
        if np.any(unmet):
            ax.plot(t[unmet], result.achieved[unmet, c], ".", color="C3", ms=3, label="not met")
        if extents is not None:
            lo, hi = ax.get_ylim()
            floor = 0.05 * float(extents[c])
            ax.set_ylim(min(lo, -floor), max(hi, floor))
        ax.set_title(f"Δ{names[c]}", fontsize=9)
        ax.set_xlabel("t [s]", fontsize=8)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.tick_params(labelsize=7)
        if c == 0:
            ax.legend(fontsize=7, frameon=False)
    for r in range(input_rows):
        ax = fig.add_subplot(grid[1 + r, :])
        for j in range(r * per_panel, min(m, (r + 1) * per_panel)):
            colour = f"C{j % 10}"
            ax.fill_between(t, result.lower[:, j], result.upper[:, j], color=colour, alpha=0.10, lw=0, step="post")
            ax.plot(t, result.lower[:, j], color=colour, ls=":", lw=0.8)
            ax.plot(t, result.upper[:, j], color=colour, ls=":", lw=0.8)
            ax.plot(t, result.u[:, j], color=colour, lw=1.4, ls=("-", "--", "-.")[j % 3], label=f"u{j + 1}")
        ax.set_ylabel("u", fontsize=8)
        ax.set_xlabel("t [s]", fontsize=8)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, frameon=False, ncol=per_panel, loc="upper right")
        ax.set_title("inputs within each frame's position and rate limits (dotted, shaded)", fontsize=8)
    n_met = int(np.count_nonzero(~unmet))
    fig.suptitle(title or f"{result.method}: {n_met} of {T} frames met", fontsize=10)
    return fig


def plot_simulation(
    result: SimulationResult,
    demands: np.ndarray,
    path: str | os.PathLike[str],
    *,
    channels: Sequence[str] | None = None,
    extents: np.ndarray | None = None,
    title: str | None = None,
) -> Figure:
    """Write :func:`draw_simulation` as a PNG.

    Parameters
    ----------
    result : SimulationResult
        From :func:`alloc.allocation.rate.simulate`.
    demands : ndarray, shape (T, k)
        The demanded sequence (relative to the origin, as ``result.achieved``).
    path : path-like
        PNG file to write.
    channels : sequence of str, optional
        Names of the k channels (default v1 ... vk).
    extents : ndarray, shape (k,), optional
        As :func:`draw_simulation`.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_simulation(result, demands, channels=channels, extents=extents, title=title)
    save_figure(fig, path)
    return fig
