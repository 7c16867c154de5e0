"""Console text of the ``alloc`` commands: tables, times, ratios and the margin row every analysis prints."""

from __future__ import annotations

import math

__all__ = ["fmt_ratio", "metrics_row", "table_text"]


def table_text(rows: list[list[str]], header: list[str]) -> str:
    """A plain-text table: the first column left-aligned, the others right-aligned, a dashed rule under the header.

    Parameters
    ----------
    rows : list of list of str
        One list of cells per row, as many as ``header``.
    header : list of str
        The column titles.

    Returns
    -------
    str
        The table's lines, no trailing newline.
    """
    widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(len(header))]

    def line(r):
        return "  ".join(str(c).rjust(w) if i else str(c).ljust(w) for i, (c, w) in enumerate(zip(r, widths)))
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


def fmt_ratio(x: float) -> str:
    """A speed-up as ``"1,234×"`` (10 and above) or ``"2.5×"``; ``"-"`` when not finite."""
    return "-" if not math.isfinite(x) else f"{x:,.0f}×" if x >= 10 else f"{x:.2g}×"


def metrics_row(label: str, res) -> list[str]:
    """The grid-margin cells of an RMS analysis: label, directions, mean(m), min(m), failure share."""
    return [label, f"{res.n_directions:,}", f"{res.mean_margin:.3f}", f"{res.min_margin:.3f}", f"{res.failure_percent:.2f} %"]
