"""Every figure alloc draws (matplotlib, Agg backend; no figure code elsewhere).

Each function takes the numbers to draw and a path, writes one PNG and closes
its figure.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .errors import InputError

if TYPE_CHECKING:
    from .allocation.compare import CompareResult
    from .geometry.ams import AttainableMomentSet

__all__ = [
    "plot_scale_agreement",
    "plot_time_histogram",
    "plot_error_histogram",
    "plot_rms_cross_sections",
    "plot_design_sweep",
    "plot_design_sections",
    "plot_margin_cdf",
    "plot_failure_cases",
    "plot_uncertainty",
    "plot_compare",
]

#: Relative errors below this are drawn at this value on log axes (exact agreement).
ERROR_FLOOR = 1e-17


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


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


def _colour(name: str, i: int) -> str:
    return METHOD_COLOURS.get(name, f"C{(i + 8) % 10}")


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 4)
    return (n + cols - 1) // cols, cols


def plot_scale_agreement(
    reference_name: str,
    reference: np.ndarray,
    scales: dict[str, np.ndarray],
    errors: dict[str, np.ndarray],
    path: str | os.PathLike[str],
    *,
    title: str,
) -> None:
    """λ of each method against the reference, with the identity line (the paper's figure 9).

    Parameters
    ----------
    reference_name : str
    reference : ndarray, shape (n,)
    scales : dict of str to ndarray, shape (n,)
        One panel per method.
    errors : dict of str to ndarray, shape (n,)
        Relative disagreement per method; its maximum is printed in the panel.
    path : path-like
        PNG file to write.
    title : str
    """
    plt = _pyplot()
    rows, cols = _grid(len(scales))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.3 * rows), squeeze=False, constrained_layout=True)
    finite = reference[np.isfinite(reference)]
    hi = float(np.max(finite)) * 1.05 if finite.size else 1.0
    for i, (ax, (name, lam)) in enumerate(zip(axes.flat, scales.items())):
        ax.plot([0, hi], [0, hi], color="0.6", lw=1, zorder=1, label="identity")
        ax.scatter(reference, lam, s=3, alpha=0.5, color=_colour(name, i), zorder=2, rasterized=True, label="directions")
        err = errors[name]
        worst = float(np.nanmax(err)) if np.any(np.isfinite(err)) else float("nan")
        failed = int(np.count_nonzero(~np.isfinite(lam)))
        note = f"max rel. err {worst:.1e}" + (f"\n{failed} failed" if failed else "")
        ax.text(0.97, 0.05, note, transform=ax.transAxes, ha="right", va="bottom", fontsize=8)
        ax.set_xlim(0, hi)
        ax.set_ylim(0, hi)
        ax.set_aspect("equal")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(f"λ by {reference_name}")
        ax.set_ylabel(f"λ by {name}")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(scales) :]:
        ax.axis("off")
    axes.flat[0].legend(loc="upper left", fontsize=8, markerscale=3)
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


def plot_time_histogram(times: dict[str, np.ndarray], path: str | os.PathLike[str], *, title: str) -> None:
    """Histogram of the time of single-direction calls per method on a log axis (the paper's figure 10).

    Parameters
    ----------
    times : dict of str to ndarray
        Seconds per call, per method.
    path : path-like
    title : str
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    allt = np.concatenate([t[t > 0] for t in times.values()])
    bins = np.logspace(np.log10(allt.min()) - 0.05, np.log10(allt.max()) + 0.05, 80)
    for i, (name, t) in enumerate(times.items()):
        med = float(np.median(t))
        label = f"{name}: median {med * 1e6:.3g} µs, {t.size:,} calls"
        ax.hist(t, bins=bins, histtype="step", lw=1.5, color=_colour(name, i), label=label)
    ax.set_xscale("log")
    ax.set_xlabel("time per single-direction call [s]")
    ax.set_ylabel("number of calls")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=11)
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


def plot_error_histogram(
    errors: dict[str, np.ndarray], tolerances: dict[str, float], path: str | os.PathLike[str], *, title: str
) -> None:
    """Histogram of the relative disagreement with the reference, per method, on a log axis.

    Exact agreement (0) is drawn at ``ERROR_FLOOR``; each method's tolerance is
    marked with a dashed line.

    Parameters
    ----------
    errors : dict of str to ndarray, shape (n,)
        Per method, the relative disagreement ``|λ - λ_ref| / λ_ref`` of each
        direction [-]; non-finite values are left out, the rest clipped to
        ``[ERROR_FLOOR, 1]``.
    tolerances : dict of str to float
        Per method, its relative tolerance [-]; one dashed line per distinct value.
    path : path-like
        The PNG file to write.
    title : str
        Title of the figure.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    bins = np.logspace(np.log10(ERROR_FLOOR), 0, 90)
    for i, (name, err) in enumerate(errors.items()):
        e = np.clip(err[np.isfinite(err)], ERROR_FLOOR, 1.0)
        ax.hist(e, bins=bins, histtype="step", lw=1.5, color=_colour(name, i), label=f"{name} (max {np.max(e):.1e})")
    for tol in sorted(set(tolerances.values())):
        ax.axvline(tol, color="0.3", ls="--", lw=1)
        ax.text(tol, ax.get_ylim()[1] * 0.95, f" tol {tol:.0e}", fontsize=8, va="top")
    ax.set_xscale("log")
    ax.set_xlabel(f"relative disagreement |λ − λ_ref| / λ_ref  (0 drawn at {ERROR_FLOOR:.0e})")
    ax.set_ylabel("number of directions")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=11)
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


#: Display units of the channels in RMS figures: (label, factor from SI).
CHANNEL_DISPLAY = {
    "n_z": ("Δn_z [-]", 1.0),
    "p_dot": ("ṗ [°/s²]", 180.0 / np.pi),
    "q_dot": ("q̇ [°/s²]", 180.0 / np.pi),
    "r_dot": ("ṙ [°/s²]", 180.0 / np.pi),
}


def _closed_curve(scale: np.ndarray, directions: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """Points ``scale * d`` in display units, the first repeated at the end, shape (n + 1, 2)."""
    pts = (np.asarray(scale)[:, None] * directions) * factors
    return np.vstack([pts, pts[:1]])


def plot_rms_cross_sections(
    sections: list[dict[str, object]],
    path: str | os.PathLike[str],
    *,
    title: str,
    channels: Sequence[str] = (),
    binding_point: np.ndarray | None = None,
    worst_point: np.ndarray | None = None,
) -> None:
    """The paper's figure 5: RMS and AMS in each channel-pair plane.

    Parameters
    ----------
    sections : list of dict
        One per channel pair, with ``pair`` (two channel names), ``directions``
        (m, 2) unit in-plane directions (SI channel units), and ``a_disturbance``,
        ``a_maneuver``, ``a_attainable`` (m,) along them.  The disturbance part
        is drawn as an area, the maneuver part stacked on it, the total RMS and
        the AMS as lines, and directions with a negative margin marked.
    path : path-like
    title : str
    channels : sequence of str
        The analysis' channels, in the order of ``binding_point`` and ``worst_point``.
    binding_point : ndarray, shape (k,), optional
        The disturbance point (plus maneuver corner) that binds the exact
        containment scale, relative to hover (SI); drawn projected onto each plane.
    worst_point : ndarray, shape (k,), optional
        ``a_RMS d`` at the searched worst direction d (SI); drawn projected,
        as a dashed ray from hover.
    """
    plt = _pyplot()
    rows, cols = (2, 3) if len(sections) > 3 else (1, len(sections))
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 4.3 * rows), squeeze=False, constrained_layout=True)
    for ax, sec in zip(axes.flat, sections):
        ci, cj = sec["pair"]
        (li, fi), (lj, fj) = CHANNEL_DISPLAY[ci], CHANNEL_DISPLAY[cj]
        d = np.asarray(sec["directions"])
        f = np.array([fi, fj])
        a_d, a_m, a_a = (np.asarray(sec[k]) for k in ("a_disturbance", "a_maneuver", "a_attainable"))
        dist, req, att = (_closed_curve(a, d, f) for a in (a_d, a_d + a_m, a_a))
        ax.fill(req[:, 0], req[:, 1], color="tab:orange", alpha=0.55, lw=0, label="maneuver part")
        ax.fill(dist[:, 0], dist[:, 1], color="tab:purple", alpha=0.75, lw=0, label="disturbance part")
        ax.plot(req[:, 0], req[:, 1], color="tab:red", lw=1.6, label="RMS")
        ax.plot(att[:, 0], att[:, 1], color="tab:blue", lw=1.6, label="AMS")
        fail = a_a < a_d + a_m
        if np.any(fail):
            pts = (a_a[fail, None] * d[fail]) * f
            ax.plot(pts[:, 0], pts[:, 1], "kx", ms=4, mew=1.0, label="m < 0 (in this plane)")
        if binding_point is not None:
            i, j = list(channels).index(ci), list(channels).index(cj)
            ax.plot(binding_point[i] * fi, binding_point[j] * fj, "D", color="black", mfc="yellow", ms=6,
                    label="binding case (projected)")
        if worst_point is not None:
            i, j = list(channels).index(ci), list(channels).index(cj)
            ax.plot([0.0, worst_point[i] * fi], [0.0, worst_point[j] * fj], "--", color="black", lw=1.0)
            ax.plot(worst_point[i] * fi, worst_point[j] * fj, "o", color="black", mfc="white", ms=5,
                    label="searched worst direction, a_RMS d (projected)")
        ax.axhline(0, color="0.7", lw=0.6)
        ax.axvline(0, color="0.7", lw=0.6)
        ax.set_xlabel(li)
        ax.set_ylabel(lj)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(sections) :]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    for ax in axes.flat[1 : len(sections)]:
        h, lab = ax.get_legend_handles_labels()
        for hh, ll in zip(h, lab):
            if ll not in labels:
                handles.append(hh)
                labels.append(ll)
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=9, bbox_to_anchor=(0.5, -0.06))
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=120, format="png", bbox_inches="tight")
    plt.close(fig)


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
) -> None:
    """The objective and the condition-number constraint against the single tilt angle (the paper's figure 11).

    Parameters
    ----------
    angles_deg : ndarray, shape (n,)
        The single tilt angle [deg].
    cost : ndarray, shape (n,)
        The objective at each angle.
    condition : ndarray, shape (n,)
        cond(S B) at each angle.
    condition_limit : float
        The constraint's limit c̄ (angles above it are shaded infeasible).
    marks : dict of str to (float, float)
        A label (e.g. "initial", "optimum") to (angle [deg], value).
    path : path-like
        The PNG to write.
    title : str
    value_label, value_symbol : str
        Name the plotted objective (J by default; the exact required scale with ``log=False``).
    log : bool
        Log scale for the objective.
    condition_label : str
        Name of the constrained condition number (cond(S B) by default).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.2), layout="constrained")
    ax.plot(angles_deg, cost, color="C0", lw=1.8, label=value_label)
    infeasible = condition > condition_limit
    if np.any(infeasible):
        ax.fill_between(angles_deg, np.nanmin(cost) * 0.9, np.nanmax(cost) * 1.1, where=infeasible, color="0.85", step="mid", label=f"cond > {condition_limit:g} (infeasible)")
    for (label, (a, c)), style in zip(marks.items(), ("o", "*", "s", "D")):
        ax.plot([a], [c], style, ms=11 if style == "*" else 8, color="C3" if style == "*" else "C1", label=f"{label}: φ = {a:.2f}°, {value_symbol} = {c:.4g}")
    ax.set_xlabel("tilt angle φ [°]")
    ax.set_ylabel(value_label + (" (log)" if log else ""))
    if log:
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(angles_deg, condition, color="C2", lw=1.4, ls="--", label=condition_label)
    ax2.axhline(condition_limit, color="C2", lw=0.8, ls=":")
    ax2.set_ylabel(condition_label + " (log)", color="C2")
    ax2.set_yscale("log")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    fig.legend(h1 + h2, l1 + l2, fontsize=8, loc="outside lower center", ncol=3)
    ax.set_title(title, fontsize=11)
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


def plot_design_sections(sections: list[dict[str, object]], path: str | os.PathLike[str], *, title: str) -> None:
    """RMS and the AMS of several designs in each channel-pair plane (the paper's figures 8, 12, 14, 15).

    Parameters
    ----------
    sections : list of dict
        From :func:`alloc.controllability.design.design_sections`.
    path : path-like
        The PNG to write.
    title : str
    """
    plt = _pyplot()
    n = len(sections)
    rows, cols = (2, 3) if n > 3 else (1, n)
    fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, 4.4 * rows), squeeze=False, constrained_layout=True)
    styles = {"initial": ("C0", "-"), "single": ("C1", "-"), "multi": ("C2", "--")}
    for ax, sec in zip(axes.flat, sections):
        ci, cj = sec["pair"]
        (li, fi), (lj, fj) = CHANNEL_DISPLAY[ci], CHANNEL_DISPLAY[cj]
        f = np.array([fi, fj])
        d = np.asarray(sec["directions"])
        req = _closed_curve(sec["a_required"], d, f)
        ax.fill(req[:, 0], req[:, 1], color="tab:red", alpha=0.25, lw=0)
        ax.plot(req[:, 0], req[:, 1], color="tab:red", lw=1.6, label="RMS")
        for i, (name, a) in enumerate(sec["a_attainable"].items()):
            colour, ls = styles.get(name, (f"C{i + 3}", "-"))
            pts = _closed_curve(a, d, f)
            ax.plot(pts[:, 0], pts[:, 1], color=colour, ls=ls, lw=1.5, label=f"AMS {name}")
        ax.axhline(0, color="0.7", lw=0.6)
        ax.axvline(0, color="0.7", lw=0.6)
        ax.set_xlabel(li)
        ax.set_ylabel(lj)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


def plot_margin_cdf(factors: dict[str, np.ndarray], path: str | os.PathLike[str], *, title: str) -> None:
    """Cumulative distribution of the margin factors λ_i of all RMS vertices (the paper's figure 13).

    Parameters
    ----------
    factors : dict of str to ndarray, shape (n,)
        Design name to its margin factors.
    path : path-like
        The PNG to write.
    title : str
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
    styles = {"initial": ("C0", "-"), "single": ("C1", "-"), "multi": ("C2", "--")}
    for i, (name, lam) in enumerate(factors.items()):
        x = np.sort(np.asarray(lam))
        y = np.arange(1, x.size + 1) / x.size
        colour, ls = styles.get(name, (f"C{i + 3}", "-"))
        ax.step(x, y, where="post", color=colour, ls=ls, lw=1.6, label=f"{name}: min {x[0]:.2f}, median {np.median(x):.2f}, max {x[-1]:.2f}")
    ax.axvline(1.0, color="0.4", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlabel("margin factor λ = a_AMS / a_RMS (log; λ < 1: RMS vertex outside the AMS)")
    ax.set_ylabel("fraction of RMS vertices")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title, fontsize=11)
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


def plot_failure_cases(rows: list[dict[str, object]], path: str | os.PathLike[str], *, title: str) -> None:
    """Every failure case, worst first: the exact scales, then the paper's grid margins and failure %.

    Parameters
    ----------
    rows : list of dict
        :meth:`alloc.controllability.failures.FailureAnalysis.rows` (a ``nominal`` row first).
        Cases where hover is lost are drawn as red bands labelled so.
    path : path-like
        The PNG to write.
    title : str
    """
    plt = _pyplot()
    n = len(rows)
    fig, (ax0, ax, ax2) = plt.subplots(1, 3, figsize=(14, 0.32 * n + 1.9), sharey=True, constrained_layout=True,
                                       gridspec_kw={"width_ratios": [1.3, 2, 1]})
    y = np.arange(n)
    labels = [str(r["case"]) for r in rows]
    lost = np.array([not r["hover_possible"] for r in rows])
    req = np.array([r["required_scale"] for r in rows], dtype=float)
    dist = np.array([r["disturbance_scale"] for r in rows], dtype=float)
    ax0.barh(y - 0.2, req, height=0.38, color=np.where(req >= 1, "tab:green", "tab:red"), label="required scale (D ⊕ M)")
    ax0.barh(y + 0.2, dist, height=0.38, color="tab:gray", alpha=0.7, label="disturbance scale (D)")
    ax0.axvline(1.0, color="k", lw=1.0, ls="--", label="controllable at ≥ 1")
    for i in np.flatnonzero(lost):
        ax0.text(0.02, y[i], "hover lost", va="center", fontsize=8)
    ax0.set_xlabel("exact containment scale in the AMS")
    ax0.legend(fontsize=7, loc="lower right")
    ax0.grid(alpha=0.3, axis="x")
    mins = np.array([r["min_margin"] if r["hover_possible"] else np.nan for r in rows], dtype=float)
    means = np.array([r["mean_margin"] if r["hover_possible"] else np.nan for r in rows], dtype=float)
    lo = max(-1.0, float(np.nanmin(mins)) if np.any(np.isfinite(mins)) else -1.0)
    lo = min(lo, 0.0)
    ax.barh(y - 0.2, np.clip(mins, lo, None), height=0.38, color=np.where(mins < 0, "tab:red", "tab:blue"), label="min(m)")
    ax.barh(y + 0.2, np.clip(means, lo, None), height=0.38, color="tab:gray", alpha=0.7, label="mean(m)")
    clipped = np.flatnonzero(mins < lo)
    for i in clipped:
        ax.text(lo, y[i] - 0.2, f" {mins[i]:.3g}", va="center", fontsize=7, color="white")
    for i in np.flatnonzero(lost):
        ax.axhspan(y[i] - 0.4, y[i] + 0.4, color="tab:red", alpha=0.25)
        ax.text(0.5 * (lo + 1.0) if lo < 0 else 0.5, y[i], "hover lost", va="center", ha="center", fontsize=8)
    ax.axvline(0, color="k", lw=0.8)
    ax0.set_yticks(y, labels, fontsize=8)
    ax0.invert_yaxis()
    ax.set_xlabel("grid margin m = (a_AMS − a_RMS)/a_AMS (sampled)" + (f", clipped at {lo:.2g}" if clipped.size else ""))
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3, axis="x")
    ax2.barh(y, [r["failure_percent"] for r in rows], color="tab:orange")
    ax2.set_xlabel("grid directions with m < 0 [%]")
    ax2.set_xlim(0, 100)
    ax2.grid(alpha=0.3, axis="x")
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


def plot_uncertainty(
    convergence: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    probability: np.ndarray,
    path: str | os.PathLike[str],
    *,
    title: str,
) -> None:
    """Monte Carlo convergence of the metrics (running mean ± 2 standard errors) and the lowest per-direction probabilities.

    Parameters
    ----------
    convergence : dict of str to (ndarray, ndarray, ndarray)
        A metric label to (N, running mean, standard error), each shape (n_samples,).
    probability : ndarray, shape (n_directions,)
        P(m >= 0) per query direction.
    path : path-like
        The PNG to write.
    title : str
    """
    plt = _pyplot()
    k = len(convergence)
    fig, axes = plt.subplots(1, k + 1, figsize=(4.4 * (k + 1), 3.9), constrained_layout=True)
    for ax, (label, (n, mean, se)) in zip(axes, convergence.items()):
        lo, hi = mean - 2 * se, mean + 2 * se
        if label.startswith("P("):  # a probability: its band and axis stay within [0, 1]
            lo, hi = np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)
            ax.set_ylim(-0.03, 1.03)
        ax.plot(n, mean, color="C0", lw=1.4)
        ax.fill_between(n, lo, hi, color="C0", alpha=0.25, lw=0, label="± 2 standard errors")
        ax.set_xscale("log")
        ax.set_xlabel("samples N")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    ax = axes[-1]
    p = np.asarray(probability)
    order = np.argsort(p, kind="stable")[: min(100, p.size)]
    low = p[order]
    ax.plot(np.arange(1, low.size + 1), low, "o-", ms=3, color="C2", lw=1)
    ax.set_xlabel("query directions, lowest probability first")
    ax.set_ylabel("P(m ≥ 0)")
    floor = float(low.min()) if low.size else 0.0
    ax.set_ylim(max(0.0, floor - max(0.005, 0.5 * (1.0 - floor))), 1.0 + 0.1 * max(0.005, 1.0 - floor))
    ax.grid(alpha=0.3)
    ax.set_title(f"{np.count_nonzero(p < 1)} of {p.size} directions have P(m ≥ 0) < 1", fontsize=9)
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)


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


def _allocator_colour(label: str, i: int) -> str:
    return ALLOCATOR_COLOURS.get(label, f"C{(i + 5) % 10}")


def plot_compare(
    result: "CompareResult",
    ams: "AttainableMomentSet",
    path: str | os.PathLike[str],
    *,
    channels: Sequence[str] | None = None,
    title: str | None = None,
) -> None:
    """Draw the sections of every reachable set through the origin, and the coverage ratios.

    One panel per channel pair (i, j): the AMS section ``{t (cos a e_i + sin a e_j) : t <= lambda}``
    (grey) and, per allocator, the curve ``rho(a)`` of the largest demand met
    along each in-plane direction.  A last panel shows each allocator's
    coverage ratio (volume share), with 2 standard errors for the Monte-Carlo
    estimates and "exact" for the closed forms.

    Parameters
    ----------
    result : CompareResult
    ams : AttainableMomentSet
        The set compared (for the axis scale and a consistency check).
    path : path-like
        PNG file to write.
    channels : sequence of str, optional
        Names of the k channels for the axis labels (default v1 ... vk).
    title : str, optional
    """
    if result.k != ams.k or result.m != ams.m:
        raise InputError(f"result is for k={result.k}, m={result.m}; the set has k={ams.k}, m={ams.m}")
    names = [f"v{i + 1}" for i in range(ams.k)] if channels is None else list(channels)
    if len(names) != ams.k:
        raise InputError(f"channels has {len(names)} names; expected {ams.k}")
    plt = _pyplot()
    pairs = list(result.sections)
    n_panels = len(pairs) + 1
    cols = min(n_panels, 4)
    rows = (n_panels + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.9 * cols, 3.7 * rows), squeeze=False, constrained_layout=True)
    flat = list(axes.flat)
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
    fig.savefig(path, dpi=130, format="png")
    plt.close(fig)
