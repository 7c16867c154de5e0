"""The verification figures: λ agreement with the reference, time per call, the disagreement's distribution.

Drawn from a :class:`~alloc.rays.verify.VerifyReport` by :func:`draw_verify`,
or from the arrays by :func:`draw_scale_agreement`,
:func:`draw_time_histogram` and :func:`draw_error_histogram`; the
``plot_*`` functions draw the same and write a PNG.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Literal

import numpy as np

from .._helpers import format_duration
from ..errors import InputError
from ._common import figure_or_new, save_figure, single_axes, wrapped_suptitle

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.axis import Axis
    from matplotlib.figure import Figure, FigureBase

    from ..rays.verify import VerifyReport

__all__ = [
    "ERROR_FLOOR",
    "METHOD_COLOURS",
    "draw_error_histogram",
    "draw_scale_agreement",
    "draw_time_histogram",
    "draw_verify",
    "plot_error_histogram",
    "plot_scale_agreement",
    "plot_time_histogram",
]

#: Relative errors below this are drawn at this value on log axes (exact agreement).
ERROR_FLOOR = 1e-17

#: One colour per method, the same in every figure.
METHOD_COLOURS = {
    "hrep": "C1",
    "triangles": "C2",
    "qhull": "C3",
    "lp:highs": "C0",
    "lp:clarabel": "C4",
    "cvxpy:HIGHS": "C5",
    "cvxpy:CLARABEL": "C6",
    "scipy": "C7",
}


def method_colour(name: str, i: int) -> str:
    """The colour of method ``name``, the ``i``-th drawn: its own from :data:`METHOD_COLOURS`, else one by position."""
    return METHOD_COLOURS.get(name, f"C{(i + 8) % 10}")


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 4)
    return (n + cols - 1) // cols, cols


def _log_seconds_axis(ax: Axes, lo: float, hi: float) -> None:
    """Log x axis in seconds with tick labels in human units (µs, ms, s) and enough major ticks."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_xscale("log")
    decades = np.log10(hi) - np.log10(lo)
    ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0,) if decades >= 3 else (1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _pos: format_duration(x)))
    ax.xaxis.set_minor_formatter(NullFormatter())


def _floor_labelled_log_axis(axis: Axis, floor: float, top: float) -> None:
    """Decade ticks from ``floor`` to ``top`` on a log axis, every other one past ten, the floor's labelled ``0``."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    decades = 10.0 ** np.arange(np.round(np.log10(floor)), np.floor(np.log10(top) + 1e-9) + 1)
    axis.set_major_locator(FixedLocator(decades[::2] if decades.size > 10 else decades))
    axis.set_minor_locator(NullLocator())
    axis.set_major_formatter(FuncFormatter(lambda x, _pos: "0" if abs(x / floor - 1) < 1e-6 else f"1e{np.log10(x):.0f}"))


def _title_and_legend(ax: Axes, title: str, *, owned: bool, legend: bool) -> None:
    """On a figure of its own: the title (wrapped) and the legend (below the axes) are the figure's; on the caller's
    axes, the axes' own, leaving the caller's figure-level title and legends alone."""
    if owned:
        if legend:
            ax.figure.legend(loc="outside lower center", ncol=2, fontsize=8, frameon=False)
        wrapped_suptitle(ax.figure, title)
        return
    if legend:
        ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)


def draw_scale_agreement(
    reference_name: str,
    reference: np.ndarray,
    scales: dict[str, np.ndarray],
    errors: dict[str, np.ndarray],
    *,
    title: str,
    tolerances: dict[str, float] | None = None,
    fig: FigureBase | None = None,
) -> FigureBase:
    """Relative disagreement of each method with the reference against λ_ref (log axis; the paper's figure 9 as differences).

    One panel per method: each direction at ``(λ_ref, |λ − λ_ref| / λ_ref)``
    on a log y axis shared by every panel, so a 1e-14 difference is as
    visible as a 1e-6 one.  Exact agreement (0) cannot sit on a log axis: it
    is drawn at ``ERROR_FLOOR`` and counted in the panel; directions where a
    method failed (λ not finite) are counted too.

    Parameters
    ----------
    reference_name : str
        The reference method (axis label).
    reference : ndarray, shape (n,)
        λ of the reference per direction [-].
    scales : dict of str to ndarray, shape (n,)
        λ per method and direction; one panel per method.
    errors : dict of str to ndarray, shape (n,)
        Relative disagreement per method and direction [-] (NaN where either
        failed); the plotted values.
    title : str
        Title of the figure (wrapped to fit).
    tolerances : dict of str to float, optional
        Per method, its relative tolerance [-]: a dashed line in the method's
        colour, and the count of directions above it.
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to add the panels (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.
    """
    rows, cols = _grid(len(scales))
    fig = figure_or_new(fig, (3.6 * cols, 3.3 * rows + 0.5))
    axes = fig.subplots(rows, cols, squeeze=False, sharey=True)
    reference = np.asarray(reference, dtype=float)
    tolerances = {} if tolerances is None else tolerances
    top = 1e-6
    for name in scales:
        err = np.asarray(errors[name], dtype=float)
        finite = err[np.isfinite(err)]
        if finite.size:
            top = max(top, float(np.max(finite)))
        if name in tolerances:
            top = max(top, float(tolerances[name]))
    top = min(10.0 ** (np.ceil(np.log10(top)) + 3), 10.0)  # room above the largest value and tolerance for the note
    positive = reference[np.isfinite(reference) & (reference > 0)]
    log_x = positive.size > 0 and float(positive.max()) > 10 * float(positive.min())
    for i, (ax, (name, lam)) in enumerate(zip(axes.flat, scales.items())):
        colour = method_colour(name, i)
        err = np.asarray(errors[name], dtype=float)
        ok = np.isfinite(err) & np.isfinite(reference)
        exact = ok & (err <= ERROR_FLOOR)
        shown = np.clip(err[ok], ERROR_FLOOR, None)
        ax.scatter(reference[ok], shown, s=4, alpha=0.5, color=colour, lw=0, rasterized=True, label="directions")
        failed = int(np.count_nonzero(~np.isfinite(np.asarray(lam, dtype=float))))
        worst = float(np.max(err[ok])) if np.any(ok) else float("nan")
        note = [f"max {worst:.1e}", f"exact (0): {np.count_nonzero(exact):,} of {err.size:,}"]
        tol = tolerances.get(name)
        if tol is not None:
            ax.axhline(tol, color=colour, ls="--", lw=1.2, label="tolerance")
            over = int(np.count_nonzero(~(err <= tol)))
            note.append(f"tol {tol:.0e}: {over:,} over")
        if failed:
            note.append(f"{failed:,} failed (not drawn)")
        ax.text(0.97, 0.97, "\n".join(note), transform=ax.transAxes, ha="right", va="top", fontsize=7.5,
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0, "pad": 1.5})
        ax.set_yscale("log")
        ax.set_ylim(ERROR_FLOOR / 3, top)
        _floor_labelled_log_axis(ax.yaxis, ERROR_FLOOR, top)
        if log_x:
            ax.set_xscale("log")
        ax.set_title(name, fontsize=10, color=colour)
        ax.set_xlabel(f"λ by {reference_name}" + (" (log)" if log_x else ""))
        ax.grid(alpha=0.3, which="major")
    for r in range(rows):
        axes[r, 0].set_ylabel("|λ − λ_ref| / λ_ref (log; 0 at the floor)")
    for ax in list(axes.flat)[len(scales) :]:
        ax.axis("off")
    wrapped_suptitle(fig, f"{title}\nexact agreement (0) drawn at {ERROR_FLOOR:.0e}, the tick labelled 0")
    return fig


def draw_time_histogram(times: dict[str, np.ndarray], *, title: str, ax: Axes | None = None) -> Axes:
    """Histogram of the time of single-direction calls per method on a log axis (the paper's figure 10).

    Each method's histogram is normalised by its own number of calls (bars
    are the share of that method's calls per bin [%], summing to 100), so
    methods timed with different call counts compare.  Tick labels and the
    legend's medians are in the unit the magnitude calls for (ns, µs, ms, s).

    Parameters
    ----------
    times : dict of str to ndarray
        Seconds per call, per method (one entry per timed call; the counts may differ).
    title : str
        Title: the figure's (wrapped to fit, legend below the axes) on a new
        figure, the axes' (legend inside) on a given ``ax``.
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure with one axes when None).

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on.
    """
    ax, owned = single_axes(ax, (8, 5.6))
    positive = [np.asarray(t, dtype=float)[np.asarray(t, dtype=float) > 0] for t in times.values()]
    allt = np.concatenate(positive) if positive else np.empty(0)
    lo, hi = (float(allt.min()), float(allt.max())) if allt.size else (1e-6, 1e-3)
    if hi <= lo * 1.5:
        lo, hi = lo / 1.5, hi * 1.5
    bins = np.logspace(np.log10(lo) - 0.05, np.log10(hi) + 0.05, 80)
    for i, ((name, t), tp) in enumerate(zip(times.items(), positive)):
        t = np.asarray(t, dtype=float)
        med = float(np.median(t)) if t.size else float("nan")
        label = f"{name}: median {format_duration(med)}, {t.size:,} calls"
        counts, _ = np.histogram(tp, bins=bins)
        ax.stairs(100.0 * counts / max(t.size, 1), bins, lw=1.5, color=method_colour(name, i), label=label)
    _log_seconds_axis(ax, bins[0], bins[-1])
    ax.set_xlabel("time per single-direction call (log)")
    ax.set_ylabel("share of the method's calls per bin [%]")
    ax.grid(alpha=0.3, which="both")
    _title_and_legend(ax, title, owned=owned, legend=True)
    return ax


def draw_error_histogram(
    errors: dict[str, np.ndarray], tolerances: dict[str, float], *, title: str, ax: Axes | None = None
) -> Axes:
    """Distribution of the relative disagreement with the reference, one row per method, on a log axis.

    Each method has its own row (nothing hides under another method): a
    histogram of ``log10`` of its disagreement, scaled to the row's largest
    bin, its tolerance as a dashed mark in the method's colour on its row,
    and in the row label the largest disagreement and the count over the
    tolerance.  Exact agreement (0) is drawn at ``ERROR_FLOOR`` (the tick
    labelled ``0``); values above 1 at 1.

    Parameters
    ----------
    errors : dict of str to ndarray, shape (n,)
        Per method, the relative disagreement ``|λ - λ_ref| / λ_ref`` of each
        direction [-]; non-finite values (failed directions) are counted, not
        drawn.
    tolerances : dict of str to float
        Per method, its relative tolerance [-].
    title : str
        Title: the figure's (wrapped to fit) on a new figure, the axes' on a given ``ax``.
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure with one axes when None).

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on.
    """
    names = list(errors)
    n = len(names)
    ax, owned = single_axes(ax, (9, 0.75 * n + 2.0))
    edges = np.linspace(np.log10(ERROR_FLOOR) - 0.25, 0.25, 70)
    edges = 10.0**edges
    labels = []
    for i, name in enumerate(names):
        colour = method_colour(name, i)
        yi = n - 1 - i
        err = np.asarray(errors[name], dtype=float)
        finite = err[np.isfinite(err)]
        counts, _ = np.histogram(np.clip(finite, ERROR_FLOOR, 1.0), bins=edges)
        height = 0.8 * counts / counts.max() if counts.size and counts.max() > 0 else counts.astype(float)
        ax.stairs(yi - 0.4 + height, edges, baseline=yi - 0.4, fill=True, color=colour, alpha=0.55, lw=0)
        ax.stairs(yi - 0.4 + height, edges, baseline=yi - 0.4, color=colour, lw=1.0)
        tol = tolerances.get(name)
        over = int(np.count_nonzero(~(err <= tol))) if tol is not None else 0
        if tol is not None:
            ax.plot([tol, tol], [yi - 0.45, yi + 0.45], color=colour, ls="--", lw=1.6)
            ax.text(tol, yi + 0.43, f" tol {tol:.0e}", color=colour, fontsize=7.5, va="top", ha="left")
        worst = f"max {float(np.max(finite)):.1e}" if finite.size else "no finite value"
        failed = err.size - finite.size
        extra = f", {failed:,} failed" if failed else ""
        exact = int(np.count_nonzero(finite <= ERROR_FLOOR))
        labels.append(f"{name}\n{worst}, {over:,} over tol{extra}\n{exact:,} of {err.size:,} exact (0)")
    ax.set_yticks(np.arange(n)[::-1], labels, fontsize=8)
    for tick, name, i in zip(ax.get_yticklabels(), names, range(n)):
        tick.set_color(method_colour(name, i))
    ax.set_ylim(-0.6, n - 0.4)
    ax.set_xscale("log")
    ax.set_xlim(edges[0], edges[-1])
    _floor_labelled_log_axis(ax.xaxis, ERROR_FLOOR, 1.0)
    ax.set_xlabel(f"relative disagreement |λ − λ_ref| / λ_ref (log; exact 0 drawn at {ERROR_FLOOR:.0e}, labelled 0)")
    ax.set_ylabel("method (bars: share of its directions, scaled per row)", fontsize=9)
    ax.grid(alpha=0.3, axis="x")
    _title_and_legend(ax, title, owned=owned, legend=False)
    return ax


def draw_verify(
    report: VerifyReport,
    *,
    figure: Literal["scale", "time", "error"] = "scale",
    title: str | None = None,
    fig: FigureBase | None = None,
) -> FigureBase:
    """One of the three figures of a verification run, from its report (what ``alloc verify`` writes).

    ``"scale"``: :func:`draw_scale_agreement` of every method but the
    reference; ``"time"``: :func:`draw_time_histogram` of every method's
    ``per_call_s``; ``"error"``: :func:`draw_error_histogram` of every method
    but the reference, with its tolerance.

    Parameters
    ----------
    report : VerifyReport
        Read through its public attributes: ``reference``, ``methods``
        (``scale``, ``rel_err``, ``tolerance``, ``per_call_s`` of each),
        ``ams.k``, ``ams.m`` and ``n_directions``.
    figure : {"scale", "time", "error"}
        Which figure.
    title : str, optional
        Default: what is drawn, with k, m and the number of directions.
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.

    Raises
    ------
    InputError
        If ``figure`` is none of the three, or it is ``"scale"`` or ``"error"``
        and the report has no method besides the reference.
    """
    if figure not in ("scale", "time", "error"):
        raise InputError(f"figure must be 'scale', 'time' or 'error'; got {figure!r}")
    label = f"k = {report.ams.k}, m = {report.ams.m}, {report.n_directions:,} directions"
    ref = report.reference
    others = {name: rep for name, rep in report.methods.items() if name != ref}
    if figure == "time":
        times = {name: rep.per_call_s for name, rep in report.methods.items()}
        text = title or f"time per single-direction call — {label}"
        ax = draw_time_histogram(times, title=text, ax=None if fig is None else fig.subplots())
        return ax.figure if fig is None else fig
    if not others:
        raise InputError(f"report has only its reference method {ref!r}; the {figure!r} figure needs another method")
    errors = {name: rep.rel_err for name, rep in others.items()}
    tolerances = {name: rep.tolerance for name, rep in others.items()}
    if figure == "scale":
        return draw_scale_agreement(ref, report.methods[ref].scale, {name: rep.scale for name, rep in others.items()}, errors,
                                    title=title or f"λ against {ref} — {label}", tolerances=tolerances, fig=fig)
    text = title or f"relative disagreement with {ref} — {label}"
    ax = draw_error_histogram(errors, tolerances, title=text, ax=None if fig is None else fig.subplots())
    return ax.figure if fig is None else fig


def plot_scale_agreement(
    reference_name: str,
    reference: np.ndarray,
    scales: dict[str, np.ndarray],
    errors: dict[str, np.ndarray],
    path: str | os.PathLike[str],
    *,
    title: str,
    tolerances: dict[str, float] | None = None,
) -> Figure:
    """Write :func:`draw_scale_agreement` as a PNG.

    Parameters
    ----------
    reference_name, reference, scales, errors
        As :func:`draw_scale_agreement`.
    path : path-like
        PNG file to write.
    title : str
        Title of the figure (wrapped to fit).
    tolerances : dict of str to float, optional
        As :func:`draw_scale_agreement`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_scale_agreement(reference_name, reference, scales, errors, title=title, tolerances=tolerances)
    save_figure(fig, path)
    return fig


def plot_time_histogram(times: dict[str, np.ndarray], path: str | os.PathLike[str], *, title: str) -> Figure:
    """Write :func:`draw_time_histogram` on a figure of its own as a PNG.

    Parameters
    ----------
    times : dict of str to ndarray
        Seconds per call, per method.
    path : path-like
        PNG file to write.
    title : str
        Title of the figure (wrapped to fit).

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_time_histogram(times, title=title).figure
    save_figure(fig, path)
    return fig


def plot_error_histogram(
    errors: dict[str, np.ndarray], tolerances: dict[str, float], path: str | os.PathLike[str], *, title: str
) -> Figure:
    """Write :func:`draw_error_histogram` on a figure of its own as a PNG.

    Parameters
    ----------
    errors : dict of str to ndarray, shape (n,)
        Per method, the relative disagreement of each direction [-].
    tolerances : dict of str to float
        Per method, its relative tolerance [-].
    path : path-like
        The PNG file to write.
    title : str
        Title of the figure (wrapped to fit).

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_error_histogram(errors, tolerances, title=title).figure
    save_figure(fig, path)
    return fig
