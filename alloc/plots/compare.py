"""The allocators compared on one set: their reach in every channel-pair section, and their coverage ratios."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ._common import figure_or_new, save_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure, FigureBase

    from ..allocation.compare import CompareResult
    from ..geometry.ams import AttainableMomentSet

__all__ = ["ALLOCATOR_COLOURS", "COMPARE_DPI", "draw_compare", "plot_compare"]

#: One colour per preset allocator, the same in every figure.
ALLOCATOR_COLOURS: dict[str, str] = {
    "pinv-clip": "C0",
    "pinv-scale": "C9",
    "rpi": "C1",
    "cgi": "C4",
    "wls": "C2",
    "wls-qcat": "C8",
    "direct": "C3",
}

#: Resolution of the comparison's PNG [dots per inch].
COMPARE_DPI = 130


def _allocator_colour(label: str, i: int) -> str:
    return ALLOCATOR_COLOURS.get(label, f"C{(i + 5) % 10}")


def draw_compare(
    result: CompareResult,
    ams: AttainableMomentSet,
    *,
    channels: Sequence[str] | None = None,
    title: str | None = None,
    fig: FigureBase | None = None,
) -> FigureBase:
    """Draw the sections of every reachable set through the origin, and the coverage ratios.

    One panel per channel pair (i, j): the AMS section ``{t (cos a e_i + sin a e_j) : t <= lambda}``
    (grey) and, per allocator, the curve ``rho(a)`` of the largest demand met
    along each in-plane direction.  A last panel shows each allocator's
    coverage ratio (volume share), with 2 standard errors for the Monte-Carlo
    estimates and "exact" for the closed forms.

    Parameters
    ----------
    result : CompareResult
        Read through ``k``, ``m``, ``labels``, ``sections`` and ``row(label).coverage``.
    ams : AttainableMomentSet
        The set compared (for the axis scale and a consistency check).
    channels : sequence of str, optional
        Names of the k channels for the axis labels (default v1 ... vk).
    title : str, optional
        The figure's title (default: k and m of the set).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to add the panels (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.

    Raises
    ------
    InputError
        If the result is not for ``ams``'s k and m, or ``channels`` has not k names.
    """
    if result.k != ams.k or result.m != ams.m:
        raise InputError(f"result is for k={result.k}, m={result.m}; the set has k={ams.k}, m={ams.m}")
    names = [f"v{i + 1}" for i in range(ams.k)] if channels is None else list(channels)
    if len(names) != ams.k:
        raise InputError(f"channels has {len(names)} names; expected {ams.k}")
    pairs = list(result.sections)
    n_panels = len(pairs) + 1
    cols = min(n_panels, 4)
    rows = (n_panels + cols - 1) // cols
    fig = figure_or_new(fig, (3.9 * cols, 3.7 * rows))
    flat = list(fig.subplots(rows, cols, squeeze=False).flat)
    labels = result.labels
    for ax, (i, j) in zip(flat, pairs):
        sec = result.sections[(i, j)]
        a = np.asarray(sec["angles"])
        lam = np.asarray(sec["lam"])
        ax.fill(lam * np.cos(a), lam * np.sin(a), color="0.88", zorder=1, label="AMS section")
        ax.plot(lam * np.cos(a), lam * np.sin(a), color="0.45", lw=1.0, zorder=2)
        for n, label in enumerate(labels):
            rho = np.asarray(sec["rho"][label])
            if label == "direct":
                kw = {"ls": "--", "lw": 2.2, "alpha": 0.7, "zorder": 3}
            elif label == "pinv-scale":
                kw = {"ls": ":", "lw": 1.8, "zorder": 4 + n}
            else:
                kw = {"ls": "-", "lw": 1.2, "zorder": 4 + n}
            ax.plot(rho * np.cos(a), rho * np.sin(a), color=_allocator_colour(label, n), label=label, **kw)
        ax.plot([0.0], [0.0], "k+", ms=8, zorder=20)
        ax.margins(0.06)
        ax.set_xlabel(f"Δ{names[i]}")
        ax.set_ylabel(f"Δ{names[j]}")
        ax.set_title(f"section through the origin: {names[i]}–{names[j]}", fontsize=9)
        ax.grid(True, lw=0.3, alpha=0.5)
    if pairs:
        handles, texts = flat[0].get_legend_handles_labels()
        fig.legend(handles, texts, loc="outside lower center", ncol=len(texts), fontsize=8, frameon=False)
    bar_ax = flat[len(pairs)]
    ratios = [result.row(label).coverage.ratio for label in labels]
    errors = [2.0 * result.row(label).coverage.standard_error for label in labels]
    exact = [result.row(label).coverage.exact for label in labels]
    x = np.arange(len(labels))
    bars = bar_ax.bar(x, ratios, yerr=errors, capsize=3, color=[_allocator_colour(lb, n) for n, lb in enumerate(labels)])
    for bar, ratio, err, is_exact in zip(bars, ratios, errors, exact):
        bar_ax.text(
            bar.get_x() + bar.get_width() / 2,
            min(ratio + err, 1.0) + 0.02,
            f"{100 * ratio:.1f}%" + ("\nexact" if is_exact else ""),
            ha="center",
            va="bottom",
            fontsize=7,
        )
    bar_ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
    bar_ax.set_ylim(0.0, 1.25)
    bar_ax.set_ylabel("share of AMS volume reached")
    bar_ax.set_title("coverage (Monte-Carlo bars: ±2 SE)", fontsize=9)
    bar_ax.grid(True, axis="y", lw=0.3, alpha=0.5)
    for ax in flat[n_panels:]:
        ax.set_visible(False)
    fig.suptitle(title or f"allocators on a set with k = {ams.k}, m = {ams.m}", fontsize=11)
    return fig


def plot_compare(
    result: CompareResult,
    ams: AttainableMomentSet,
    path: str | os.PathLike[str],
    *,
    channels: Sequence[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Write :func:`draw_compare` as a PNG.

    Parameters
    ----------
    result : CompareResult
        The comparison.
    ams : AttainableMomentSet
        The set compared (for the axis scale and a consistency check).
    path : path-like
        PNG file to write.
    channels : sequence of str, optional
        Names of the k channels for the axis labels (default v1 ... vk).
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_compare(result, ams, channels=channels, title=title)
    save_figure(fig, path, dpi=COMPARE_DPI)
    return fig
