"""What every figure shares: new figures on the Agg canvas, the one way to save, titles that fit, channel units.

Figures are :class:`matplotlib.figure.Figure` objects made directly (never
through pyplot), so no backend is selected or switched and no figure manager
is created: a notebook's or a GUI's backend stays as its user set it.
"""

from __future__ import annotations

import os
import textwrap
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.backend_bases import RendererBase
    from matplotlib.figure import Figure, FigureBase
    from matplotlib.text import Text

__all__ = [
    "CHANNEL_DISPLAY",
    "FIGURE_DPI",
    "closed_curve",
    "figure_or_new",
    "new_figure",
    "renderer_of",
    "save_figure",
    "single_axes",
    "wrapped_suptitle",
]

#: Resolution of every PNG [dots per inch] unless a figure states its own.
FIGURE_DPI = 120

#: Display units of the channels in RMS figures: (label, factor from SI).
CHANNEL_DISPLAY = {
    "n_z": ("Δn_z [-]", 1.0),
    "p_dot": ("ṗ [°/s²]", 180.0 / np.pi),
    "q_dot": ("q̇ [°/s²]", 180.0 / np.pi),
    "r_dot": ("ṙ [°/s²]", 180.0 / np.pi),
}


def new_figure(figsize: tuple[float, float], *, layout: str | None = "constrained") -> Figure:
    """A standalone figure on the Agg canvas: not known to pyplot, no backend selected.

    Parameters
    ----------
    figsize : (float, float)
        Width and height [inch].
    layout : str or None
        Matplotlib's layout engine (``"constrained"`` by default).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def figure_or_new(fig: FigureBase | None, figsize: tuple[float, float], *, layout: str | None = "constrained") -> FigureBase:
    """``fig`` when given (a figure or subfigure the caller owns), else :func:`new_figure` ``(figsize, layout)``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure or SubFigure or None
        Where to draw; panels are added to it.
    figsize : (float, float)
        Size of the new figure [inch] when ``fig`` is None.
    layout : str or None
        Layout engine of the new figure.

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
    """
    return new_figure(figsize, layout=layout) if fig is None else fig


def single_axes(ax: Axes | None, figsize: tuple[float, float], *, layout: str | None = "constrained") -> tuple[Axes, bool]:
    """``(ax, False)`` when given, else the one axes of a :func:`new_figure` and True (the figure is the drawer's own).

    Parameters
    ----------
    ax : matplotlib.axes.Axes or None
        The caller's axes.
    figsize : (float, float)
        Size of the new figure [inch] when ``ax`` is None.
    layout : str or None
        Layout engine of the new figure.

    Returns
    -------
    ax : matplotlib.axes.Axes
    owned : bool
        Whether the figure was made here (then figure-level titles and legends
        are the drawer's to add).
    """
    if ax is not None:
        return ax, False
    return new_figure(figsize, layout=layout).subplots(), True


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: float = FIGURE_DPI) -> None:
    """Write ``fig`` as a PNG with matplotlib's Agg renderer (no pyplot, nothing global closed).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure to write.
    path : path-like
        The PNG file.
    dpi : float
        Resolution [dots per inch].
    """
    fig.savefig(path, dpi=dpi, format="png")


def renderer_of(fig: FigureBase) -> RendererBase:
    """The renderer that measures text as the PNG will draw it (a fresh Agg one when the canvas has none).

    Parameters
    ----------
    fig : matplotlib.figure.Figure or SubFigure

    Returns
    -------
    matplotlib.backend_bases.RendererBase
    """
    get = getattr(fig.canvas, "get_renderer", None)
    if get is not None:
        return get()
    from matplotlib.backends.backend_agg import RendererAgg

    root = fig.figure
    return RendererAgg(root.bbox.width, root.bbox.height, root.dpi)


def wrapped_suptitle(fig: FigureBase, title: str, *, fontsize: float = 11) -> Text:
    """Set ``title`` as the figure's title, wrapped at spaces until it fits inside the figure's width.

    Parameters
    ----------
    fig : matplotlib.figure.Figure or SubFigure
    title : str
        May hold line breaks; each line is wrapped on its own.
    fontsize : float
        [pt].

    Returns
    -------
    matplotlib.text.Text
    """
    text = fig.suptitle(title, fontsize=fontsize)
    renderer = renderer_of(fig)
    limit = 0.97 * fig.bbox.width
    lines = title.split("\n")
    width = max(len(line) for line in lines)
    while text.get_window_extent(renderer).width > limit and width > 12:
        width = int(width * 0.9)
        text.set_text("\n".join(textwrap.fill(line, width, break_on_hyphens=False, break_long_words=False) for line in lines))
    return text


def closed_curve(scale: np.ndarray, directions: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """Points ``scale * d`` in display units, the first repeated at the end.

    Parameters
    ----------
    scale : ndarray, shape (n,)
        Distance along each direction (SI channel units).
    directions : ndarray, shape (n, 2)
        In-plane directions.
    factors : ndarray, shape (2,)
        SI to display factor of each axis.

    Returns
    -------
    ndarray, shape (n + 1, 2)
    """
    pts = (np.asarray(scale)[:, None] * directions) * factors
    return np.vstack([pts, pts[:1]])
