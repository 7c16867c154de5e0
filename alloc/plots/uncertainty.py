"""Monte Carlo convergence of the metrics under parameter uncertainty, and the lowest per-direction probabilities."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ._common import figure_or_new, save_figure, wrapped_suptitle

if TYPE_CHECKING:
    from matplotlib.figure import Figure, FigureBase

    from ..controllability.uncertainty import UncertaintyResult

__all__ = ["RESULT_METRICS", "draw_uncertainty", "plot_uncertainty"]

#: The metrics of an :class:`~alloc.controllability.uncertainty.UncertaintyResult` drawn, label to metric name.
RESULT_METRICS = {
    "P(controllable), exact": "controllable",
    "mean required_scale (exact)": "required_scale",
    "P(eq. 31 on the grid)": "grid_controllable",
    "mean of min(m)": "min_margin",
}


def _wilson_interval(successes: np.ndarray, n: np.ndarray, *, z: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`alloc.controllability.uncertainty.wilson_interval` (the figures and the reports use one formula)."""
    from ..controllability.uncertainty import wilson_interval

    return wilson_interval(successes, n, z=z)


def draw_uncertainty(
    convergence: UncertaintyResult | dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    probability: np.ndarray | None = None,
    *,
    title: str | None = None,
    n_samples: int | None = None,
    proportions: Sequence[str] | None = None,
    bounds: dict[str, tuple[float, float]] | None = None,
    shown: int = 100,
    fig: FigureBase | None = None,
) -> FigureBase:
    """Monte Carlo convergence of the metrics with their uncertainty, and the lowest per-direction probabilities.

    A metric that is a proportion of 0/1 outcomes (P(…)) gets the Wilson
    score interval (z = 2, about 95 %): it stays inside [0, 1] and is not of
    zero width while every sample so far agrees (before the first failure).
    Any other metric gets its running mean ± 2 standard errors, clipped to
    its ``bounds`` (percentages to [0, 100]); where every sample so far is
    equal the standard error estimates nothing, so that stretch is shaded and
    labelled instead of drawn as a zero-width band.  The last panel shows the
    ``shown`` lowest of the per-direction P(m ≥ 0), with their Wilson
    intervals when the number of samples is known, and says how many of how
    many directions are drawn.

    Parameters
    ----------
    convergence : UncertaintyResult or dict of str to (ndarray, ndarray, ndarray)
        An :class:`~alloc.controllability.uncertainty.UncertaintyResult` (the
        :meth:`~alloc.controllability.uncertainty.UncertaintyResult.convergence`
        of each metric of :data:`RESULT_METRICS`, its ``probability`` and
        ``n_samples`` are drawn; leave ``probability`` and ``n_samples``
        out), or a metric label to (N, running mean, standard error), each
        shape (n_samples,).
    probability : ndarray, shape (n_directions,)
        P(m >= 0) per query direction; required with a dict ``convergence``.
    title : str, optional
        Title of the figure (wrapped to fit); default names the samples drawn.
    n_samples : int, optional
        Samples behind ``probability`` (default: the largest N of ``convergence``).
    proportions : sequence of str, optional
        Labels of ``convergence`` whose metric is a 0/1 outcome (default: the
        labels that start with ``"P("``).
    bounds : dict of str to (float, float), optional
        Per label, the range the metric cannot leave; the band and the axis
        are clipped to it (default: [0, 1] for proportions, [0, 100] for
        labels with ``%`` or ``percent`` in them).
    shown : int
        How many of the lowest direction probabilities to draw.
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to add the panels (a new figure when None).

    Returns
    -------
    matplotlib.figure.Figure or SubFigure
        The figure drawn on.

    Raises
    ------
    InputError
        If ``probability`` is missing with a dict, or given with a result.
    """
    if not isinstance(convergence, dict):
        if probability is not None or n_samples is not None:
            raise InputError("probability and n_samples are taken from the UncertaintyResult; give them only with a dict "
                             "of convergence curves")
        result = convergence
        convergence = {label: result.convergence(name) for label, name in RESULT_METRICS.items()}
        probability, n_samples = result.probability, result.n_samples
        if title is None:
            title = f"{result.plant_name}: {n_samples} {result.sampler} samples of {', '.join(sorted(result.parameters))}"
    elif probability is None:
        raise InputError("probability is required with a dict of convergence curves; expected an array of P(m >= 0) "
                         "per direction")
    title = "Monte Carlo convergence under parameter uncertainty" if title is None else title
    k = len(convergence)
    props = {lab for lab in convergence if lab.startswith("P(")} if proportions is None else set(proportions)
    limits = {lab: (0.0, 1.0) for lab in props}
    limits |= {lab: (0.0, 100.0) for lab in convergence if lab not in props and ("%" in lab or "percent" in lab)}
    limits |= dict(bounds or {})
    cols = min(k + 1, 3)
    rows = (k + 1 + cols - 1) // cols
    fig = figure_or_new(fig, (4.6 * cols, 3.6 * rows + 0.4))
    flat = list(fig.subplots(rows, cols, squeeze=False).flat)
    for ax, (label, (n, mean, se)) in zip(flat, convergence.items()):
        n, mean, se = (np.asarray(a, dtype=float) for a in (n, mean, se))
        ax.plot(n, mean, color="C0", lw=1.4, label="running mean")
        if label in props:
            lo, hi = _wilson_interval(mean * n, n)
            ax.fill_between(n, lo, hi, color="C0", alpha=0.25, lw=0, label="Wilson interval (z = 2, ≈ 95 %)")
        else:
            lo, hi = mean - 2 * se, mean + 2 * se
            if label in limits:
                lo, hi = np.clip(lo, *limits[label]), np.clip(hi, *limits[label])
            spread = np.flatnonzero(se > 0)
            first = int(spread[0]) if spread.size else n.size
            if first < n.size:
                ax.fill_between(n[first:], lo[first:], hi[first:], color="C0", alpha=0.25, lw=0, label="± 2 standard errors")
            if first > 0:
                end = n[min(first, n.size - 1)]
                ax.axvspan(n[0], end, color="0.6", alpha=0.2, hatch="//", lw=0,
                           label=f"N ≤ {int(n[first - 1]):,}: all samples equal, no spread to estimate")
        if label in limits:  # proportions on their whole range; other bounded metrics zoomed, never past the bounds
            a, b = limits[label]
            pad = 0.03 * (b - a)
            bottom, top = ax.get_ylim()
            ax.set_ylim((a - pad, b + pad) if label in props else (max(bottom, a - pad), min(top, b + pad)))
        ax.set_xscale("log")
        ax.set_xlabel("samples N (log)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="best")
    ax = flat[k]
    p = np.asarray(probability, dtype=float)
    if n_samples is None and convergence:
        n_samples = int(max(np.max(np.asarray(c[0])) for c in convergence.values()))
    order = np.argsort(p, kind="stable")[: min(shown, p.size)]
    low = p[order]
    x = np.arange(1, low.size + 1)
    ax.plot(x, low, "o-", ms=3, color="C2", lw=1, label="P(m ≥ 0)")
    floor = float(low.min()) if low.size else 1.0
    if n_samples:
        lo, hi = _wilson_interval(low * n_samples, np.full(low.size, n_samples))
        ax.fill_between(x, lo, hi, color="C2", alpha=0.25, lw=0, label=f"Wilson interval, {n_samples:,} samples (z = 2)")
        floor = min(floor, float(lo.min()) if lo.size else floor)
    ax.set_xlabel("query directions, lowest P first")
    ax.set_ylabel("P(m ≥ 0)")
    ax.set_ylim(max(0.0, floor - 0.1 * (1.0 - floor) - 0.005), 1.0 + 0.05 * (1.0 - floor) + 0.005)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"the lowest {low.size:,} of {p.size:,} directions drawn\n{np.count_nonzero(p < 1):,} of {p.size:,} "
                 "have P(m ≥ 0) < 1", fontsize=8.5)
    for a in flat[k + 1 :]:
        a.axis("off")
    wrapped_suptitle(fig, title)
    return fig


def plot_uncertainty(
    convergence: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    probability: np.ndarray,
    path: str | os.PathLike[str],
    *,
    title: str,
    n_samples: int | None = None,
    proportions: Sequence[str] | None = None,
    bounds: dict[str, tuple[float, float]] | None = None,
    shown: int = 100,
) -> Figure:
    """Write :func:`draw_uncertainty` as a PNG.

    Parameters
    ----------
    convergence : dict of str to (ndarray, ndarray, ndarray)
        A metric label to (N, running mean, standard error), each shape (n_samples,).
    probability : ndarray, shape (n_directions,)
        P(m >= 0) per query direction.
    path : path-like
        The PNG to write.
    title : str
        Title of the figure (wrapped to fit).
    n_samples, proportions, bounds, shown
        As :func:`draw_uncertainty`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure written (standalone, not known to pyplot).
    """
    fig = draw_uncertainty(convergence, probability, title=title, n_samples=n_samples, proportions=proportions,
                           bounds=bounds, shown=shown)
    save_figure(fig, path)
    return fig
