"""Small helpers several modules share: read-only array copies, JSON-ready floats and duration text."""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError

__all__ = ["DURATION_STYLES", "finite_or_none", "format_duration", "readonly"]


def readonly(arr: object, dtype: type | None = None) -> np.ndarray:
    """A C-contiguous, read-only copy of ``arr`` (a result's arrays cannot be changed under it).

    Parameters
    ----------
    arr : array_like
        Any shape.
    dtype : type or None
        The copy's dtype; None keeps ``arr``'s.

    Returns
    -------
    numpy.ndarray
        Same shape as ``arr``, ``flags.writeable`` False.
    """
    out = np.array(arr, dtype=dtype, order="C", copy=True)
    out.flags.writeable = False
    return out


def finite_or_none(value: float) -> float | None:
    """A float for JSON: ``float(value)`` when finite, None for inf and NaN.

    Parameters
    ----------
    value : float
        Any real number.

    Returns
    -------
    float or None
    """
    return float(value) if math.isfinite(value) else None


#: The styles of :func:`format_duration`.
DURATION_STYLES: tuple[str, ...] = ("si", "clock", "estimate")


def format_duration(seconds: float, style: str = "si", *, digits: int = 3) -> str:
    """A duration as text, in the one place the package formats durations.

    Parameters
    ----------
    seconds : float
        The duration [s].
    style : {"si", "clock", "estimate"}
        ``"si"`` (default): the unit its magnitude calls for, ``"850 ns"``,
        ``"28.3 µs"``, ``"1.7 ms"``, ``"2.5 s"`` (rounded to ``digits``
        significant digits first, so 999.96e-6 s is ``"1 ms"``); a timing in
        a table or a figure.  ``"clock"``: an elapsed time, ``"0.42 s"``,
        ``"4 min 05 s"``, ``"1 h 02 min"``.  ``"estimate"``: a predicted run
        time, ``"90 s"``, ``"33.3 min"``, ``"64 h"`` (3 significant digits).
    digits : int
        Significant digits of the ``"si"`` style (trailing zeros dropped).

    Returns
    -------
    str
        ``"-"`` for a non-finite or negative duration.

    Raises
    ------
    InputError
        For an unknown ``style``.
    """
    if style not in DURATION_STYLES:
        raise InputError(f"style must be one of {', '.join(DURATION_STYLES)}; got {style!r}")
    x = float(seconds)
    if not math.isfinite(x) or x < 0:
        return "-"
    if style == "clock":
        if x < 60:
            return f"{x:.3g} s"
        minutes, sec = divmod(round(x), 60)
        if minutes < 60:
            return f"{minutes} min {sec:02d} s"
        hours, minutes = divmod(minutes, 60)
        return f"{hours} h {minutes:02d} min"
    if style == "estimate":
        if x < 120:
            return f"{x:.3g} s"
        if x < 7200:
            return f"{x / 60:.3g} min"
        return f"{x / 3600:.3g} h"
    if x == 0:
        return "0 s"
    x = float(f"{x:.{digits}g}")  # round first, so 999.96e-6 becomes 1 ms, not 1e+03 µs
    for unit, factor in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if x >= factor * (1 - 1e-12):
            return f"{x / factor:.{digits}g} {unit}"
    return f"{x / 1e-9:.{digits}g} ns"
