"""The paper's figure 5: the RMS and the AMS in each channel-pair plane, with a zoom where the RMS is small."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ._common import CHANNEL_DISPLAY, closed_curve, figure_or_new, save_figure, wrapped_suptitle

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure, FigureBase

    from ..controllability.rms import RMSResult

__all__ = ["RMS_ZOOM_GAIN", "RMS_ZOOM_MIN_GAIN", "draw_rms_cross_sections", "plot_rms_cross_sections"]

#: A panel gets a zoom inset when the inset draws the RMS at least this many times larger along one axis ...
RMS_ZOOM_GAIN = 2.0
#: ... and no less than this share of its size in the panel along the other.
RMS_ZOOM_MIN_GAIN = 0.25


def _draw_rms_section(
    ax: Axes, sec: dict[str, object], *, channels: Sequence[str], binding_point, worst_point, labels: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Draw one channel-pair section on ``ax``; returns the RMS's points (with hover and the marks) and the AMS's, display units, (p, 2)."""
    ci, cj = sec["pair"]
    fi, fj = CHANNEL_DISPLAY[ci][1], CHANNEL_DISPLAY[cj][1]
    d = np.asarray(sec["directions"])
    f = np.array([fi, fj])
    a_d, a_m, a_a = (np.asarray(sec[k]) for k in ("a_disturbance", "a_maneuver", "a_attainable"))
    dist, req, att = (closed_curve(a, d, f) for a in (a_d, a_d + a_m, a_a))

    def lab(text: str) -> str | None:
        return text if labels else None

    ax.fill(req[:, 0], req[:, 1], color="tab:orange", alpha=0.55, lw=0, label=lab("maneuver part"))
    ax.fill(dist[:, 0], dist[:, 1], color="tab:purple", alpha=0.75, lw=0, label=lab("disturbance part"))
    ax.plot(req[:, 0], req[:, 1], color="tab:red", lw=1.6, label=lab("RMS"))
    ax.plot(att[:, 0], att[:, 1], color="tab:blue", lw=1.6, label=lab("AMS"))
    own = [req, np.zeros((1, 2))]
    fail = a_a < a_d + a_m
    if np.any(fail):
        pts = (a_a[fail, None] * d[fail]) * f
        ax.plot(pts[:, 0], pts[:, 1], "kx", ms=4, mew=1.0, label=lab("m < 0 (in this plane)"))
    if binding_point is not None:
        i, j = list(channels).index(ci), list(channels).index(cj)
        pt = np.array([binding_point[i] * fi, binding_point[j] * fj])
        ax.plot(*pt, "D", color="black", mfc="yellow", ms=6, label=lab("binding case (projected)"))
        own.append(pt[None])
    if worst_point is not None:
        i, j = list(channels).index(ci), list(channels).index(cj)
        pt = np.array([worst_point[i] * fi, worst_point[j] * fj])
        ax.plot([0.0, pt[0]], [0.0, pt[1]], "--", color="black", lw=1.0)
        ax.plot(*pt, "o", color="black", mfc="white", ms=5, label=lab("searched worst direction, a_RMS d (projected)"))
        own.append(pt[None])
    ax.axhline(0, color="0.7", lw=0.6)
    ax.axvline(0, color="0.7", lw=0.6)
    ax.grid(alpha=0.3)
    return np.vstack(own), att


def _zoom_box(points: np.ndarray, full: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
    """Axis limits around ``points`` (p, 2) with a margin; an axis where they have no extent gets 5 % of ``full`` (2,)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.where(hi - lo > 1e-3 * full, hi - lo, 0.05 * full)
    mid = 0.5 * (lo + hi)
    lo, hi = mid - 0.6 * span, mid + 0.6 * span
    return (float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1]))


def _count_inside(points: np.ndarray, box: tuple[float, float, float, float]) -> int:
    """How many of ``points`` (p, 2) lie in ``box`` = (x0, x1, y0, y1)."""
    x, y = points[:, 0], points[:, 1]
    return int(np.count_nonzero((x >= box[0]) & (x <= box[1]) & (y >= box[2]) & (y <= box[3])))


def _inset_place(own: np.ndarray, other: np.ndarray) -> tuple[tuple[float, float], float]:
    """Lower-left corner and size (axes fractions) of a zoom inset: the largest, in the corner covering least.

    ``own`` (p, 2) are the zoomed points and ``other`` (q, 2) the rest, in axes
    fractions; hiding one of ``own`` costs as much as hiding 1000 others.  The
    box counted includes room for the inset's tick labels and title.
    """
    best = None
    for size in (0.42, 0.36, 0.3):
        left, right, bottom, top = 0.13, 1 - size - 0.02, 0.09, 1 - size - 0.07
        for c in ((right, top), (left, top), (left, bottom), (right, bottom)):
            box = (c[0] - 0.11, c[0] + size + 0.01, c[1] - 0.08, c[1] + size + 0.06)
            cost = 1000 * _count_inside(own, box) + _count_inside(other, box)
            if best is None or cost < best[0]:
                best = (cost, c, size)
        if best[0] < 1000:  # this size hides none of the zoomed points
            break
    return best[1], best[2]


def _binding_point(result: RMSResult) -> np.ndarray | None:
    """``point + maneuver corner`` of the required scale's binding case, or None.

    Parameters
    ----------
    result : RMSResult
        Read through ``result.exact.required_binding``.

    Returns
    -------
    ndarray, shape (k,), or None
        Relative to hover, SI channel units; None when no case binds.
    """
    b = result.exact.required_binding
    if b is None:
        return None
    return b.point + (0.0 if b.maneuver_corner is None else b.maneuver_corner)


def draw_rms_cross_sections(
    sections: RMSResult | list[dict[str, object]],
    *,
    title: str | None = None,
    channels: Sequence[str] = (),
    binding_point: np.ndarray | None = None,
    worst_point: np.ndarray | None = None,
    zoom: bool = True,
    fig: FigureBase | None = None,
) -> FigureBase:
    """The paper's figure 5: RMS and AMS in each channel-pair plane, with a zoom where the RMS is small.

    When the RMS (with hover, the binding point and the searched worst
    point) is small in a panel, an inset shows it enlarged (same units; its
    box marked on the panel), in the panel corner that covers the least of
    the sets: wherever the inset draws it at least ``RMS_ZOOM_GAIN`` times
    larger along one axis and at least ``RMS_ZOOM_MIN_GAIN`` of its panel
    size along the other.

    Parameters
    ----------
    sections : RMSResult or list of dict
        An :class:`~alloc.controllability.rms.RMSResult` (its
        :func:`~alloc.controllability.sections.plane_sections`, its
        ``channels``, the binding case of its exact containment and its
        searched worst direction ``worst_direction.a_required *
        worst_direction.direction`` are drawn; leave ``channels``,
        ``binding_point`` and ``worst_point`` out), or the sections
        themselves: one dict per channel pair, with ``pair`` (two channel
        names), ``directions`` (n, 2) unit in-plane directions (SI channel
        units), and ``a_disturbance``, ``a_maneuver``, ``a_attainable`` (n,)
        along them.  The disturbance part is drawn as an area, the maneuver
        part stacked on it, the total RMS and the AMS as lines, and
        directions with a negative margin marked.
    title : str, optional
        Title of the figure (wrapped to fit); default names what is drawn.
    channels : sequence of str
        The analysis' channels, in the order of ``binding_point`` and ``worst_point``.
    binding_point : ndarray, shape (k,), optional
        The disturbance point (plus maneuver corner) that binds the exact
        containment scale, relative to hover (SI); drawn projected onto each plane.
    worst_point : ndarray, shape (k,), optional
        ``a_RMS d`` at the searched worst direction d (SI); drawn projected,
        as a dashed ray from hover.
    zoom : bool
        Add the zoom insets where the RMS is small (default True).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to add the panels (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.
    """
    if not isinstance(sections, list | tuple):
        from ..controllability.sections import plane_sections
        from ..errors import InputError

        if channels or binding_point is not None or worst_point is not None:
            raise InputError("channels, binding_point and worst_point are taken from the RMSResult; give them only with "
                             "a list of sections")
        result = sections
        sections = plane_sections(result)
        channels = result.channels
        binding_point = _binding_point(result)
        worst_point = result.worst_direction.a_required * result.worst_direction.direction
    title = "RMS (disturbance + maneuver) and AMS in the channel-pair planes" if title is None else title
    rows, cols = (2, 3) if len(sections) > 3 else (1, len(sections))
    fig = figure_or_new(fig, (4.6 * cols, 4.3 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, sec in zip(axes.flat, sections):
        ci, cj = sec["pair"]
        own, att = _draw_rms_section(ax, sec, channels=channels, binding_point=binding_point, worst_point=worst_point, labels=True)
        ax.set_xlabel(CHANNEL_DISPLAY[ci][0])
        ax.set_ylabel(CHANNEL_DISPLAY[cj][0])
        if not zoom:
            continue
        ax.autoscale_view()
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        full = np.array([x1 - x0, y1 - y0])
        (zx0, zx1), (zy0, zy1) = _zoom_box(own, full)
        zx0, zx1, zy0, zy1 = max(zx0, x0), min(zx1, x1), max(zy0, y0), min(zy1, y1)  # never past the panel's own view
        own_f, att_f = (own - [x0, y0]) / full, (att - [x0, y0]) / full  # in axes fractions
        corner, size = _inset_place(own_f, att_f)
        gain = size * full / np.array([zx1 - zx0, zy1 - zy0])  # how much larger the RMS is drawn in the inset, per axis
        if gain.max() < RMS_ZOOM_GAIN or gain.min() < RMS_ZOOM_MIN_GAIN:
            continue
        inset = ax.inset_axes([corner[0], corner[1], size, size])
        _draw_rms_section(inset, sec, channels=channels, binding_point=binding_point, worst_point=worst_point, labels=False)
        inset.set_xlim(zx0, zx1)
        inset.set_ylim(zy0, zy1)
        inset.tick_params(labelsize=6.5, length=2, pad=1)
        inset.set_title("zoom on the RMS (same units)", fontsize=7, pad=2)
        inset.set_facecolor("white")
        ax.indicate_inset_zoom(inset, edgecolor="0.3")
    for ax in list(axes.flat)[len(sections) :]:
        ax.axis("off")
    handles, labels = [], []
    for ax in axes.flat[: len(sections)]:
        for hh, ll in zip(*ax.get_legend_handles_labels()):
            if ll not in labels:
                handles.append(hh)
                labels.append(ll)
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=9, frameon=False)
    wrapped_suptitle(fig, title)
    return fig


def plot_rms_cross_sections(
    sections: list[dict[str, object]],
    path: str | os.PathLike[str],
    *,
    title: str,
    channels: Sequence[str] = (),
    binding_point: np.ndarray | None = None,
    worst_point: np.ndarray | None = None,
    zoom: bool = True,
) -> Figure:
    """Write :func:`draw_rms_cross_sections` as a PNG.

    Parameters
    ----------
    sections : list of dict or RMSResult
        As :func:`draw_rms_cross_sections`.
    path : path-like
        The PNG to write.
    title : str
        Title of the figure (wrapped to fit).
    channels, binding_point, worst_point, zoom
        As :func:`draw_rms_cross_sections`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_rms_cross_sections(sections, title=title, channels=channels, binding_point=binding_point,
                                  worst_point=worst_point, zoom=zoom)
    save_figure(fig, path)
    return fig
