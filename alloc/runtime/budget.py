"""Runs refused before they take hours: a time estimate from a short calibration against a stated limit.

A long run (millions of linear programs) is estimated before it starts:
first from a pessimistic cost per item (:func:`require_time` with
``per_item_s``), and only when that bound exceeds the limit, from a short
calibration run of the real work (:func:`calibrated_seconds`).  A run whose
estimate exceeds the limit is refused with the numbers; the user can go on
with the command's ``--yes`` or by raising ``ALLOC_TIME_LIMIT_S``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from .._helpers import format_duration
from ..errors import InputError

__all__ = ["DEFAULT_TIME_LIMIT_S", "calibrated_seconds", "require_time", "time_limit_s"]

#: Longest run a command starts without being asked to (``--yes``) [s]; override: ``ALLOC_TIME_LIMIT_S``.
DEFAULT_TIME_LIMIT_S = 1800.0


def time_limit_s() -> float:
    """The time limit [s]: ``ALLOC_TIME_LIMIT_S`` if set, else :data:`DEFAULT_TIME_LIMIT_S`.

    Returns
    -------
    float

    Raises
    ------
    SettingError
        The variable is set but is not a positive number of seconds.
    """
    from .._validate import positive_setting

    return positive_setting("ALLOC_TIME_LIMIT_S", DEFAULT_TIME_LIMIT_S, what="seconds", example="7200")


def calibrated_seconds(work: Callable[[int], None], n_items: int, *, calibration: int) -> float:
    """Estimate the seconds ``work`` takes for ``n_items`` by timing it on ``calibration`` items.

    Parameters
    ----------
    work : callable
        ``work(c)`` does the real work on ``c`` items (its result is dropped).
    n_items : int
        Items the run would do.
    calibration : int
        Items timed (at least 1; at most ``n_items``).

    Returns
    -------
    float
        ``n_items`` times the measured seconds per item [s].
    """
    c = max(1, min(int(calibration), int(n_items)))
    start = time.perf_counter()
    work(c)
    return (time.perf_counter() - start) / c * n_items


def require_time(what: str, seconds: float, *, how: str, advice: str, allowed: bool = False) -> None:
    """Refuse a run estimated to take longer than :func:`time_limit_s`, unless ``allowed``.

    Parameters
    ----------
    what : str
        The request, for the message (``"--directions 10000000 (50,000,000 LPs)"``).
    seconds : float
        The estimate [s].
    how : str
        How it was estimated (``"from 40 LPs timed here"``).
    advice : str
        What to ask for instead, and how to go on (``"ask for fewer directions, or pass --yes"``).
    allowed : bool
        The user asked to go on (``--yes``): never refuse.

    Raises
    ------
    InputError
        Naming the request, the estimate, how it was made and the limit.
    """
    limit = time_limit_s()
    if allowed or seconds <= limit:
        return
    raise InputError(
        f"{what} would take about {format_duration(seconds, 'estimate')} ({how}), more than the {format_duration(limit, 'estimate')} alloc starts without "
        f"being asked (ALLOC_TIME_LIMIT_S): {advice}"
    )
