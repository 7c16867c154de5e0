"""Margins of an attainable set over a required one: equation 32, its statistics, and λ from hover.

Every part of alloc that judges a margin (the RMS analysis, failures,
uncertainty, the design study) takes these from here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._result import Result
from ..errors import OriginOutsideError
from ..geometry.ams import AttainableMomentSet
from ..rays import boundary_scale

__all__ = ["GridMetrics", "HoverScale", "MarginStats", "hover_scale", "margin_stats_per_row", "margins"]


def margins(a_attainable: np.ndarray, a_required: np.ndarray) -> np.ndarray:
    """Equation 32: ``m = (a_AMS - a_RMS) / a_AMS``; ``-inf`` where nothing is attainable but something is required.

    Parameters
    ----------
    a_attainable, a_required : ndarray, shape (n,)
        Ray scales of the attainable and the required set along the same directions.

    Returns
    -------
    ndarray, shape (n,)
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        m = (a_attainable - a_required) / a_attainable
    return np.where(a_attainable > 0, m, np.where(a_required > 0, -np.inf, 0.0))


@dataclass(frozen=True, repr=False)
class MarginStats(Result):
    """The paper's grid metrics of one margin vector (sampled: they see only the directions given).

    Attributes
    ----------
    n_directions : int
    mean_margin, min_margin : float
        Mean and minimum of equation 32 over the directions (NaN when there are none).
    failure_percent : float
        Percentage of directions with m < 0 (100 when the set is lost).
    grid_controllable : bool
        Equation 31 on these directions: every m >= 0.
    """

    _summary_fields = ("mean_margin", "min_margin", "failure_percent")

    n_directions: int
    mean_margin: float
    min_margin: float
    failure_percent: float
    grid_controllable: bool

    @classmethod
    def of(cls, margin: np.ndarray | None, n_directions: int = 0) -> MarginStats:
        """Statistics of ``margin`` (shape (n,)); ``None`` is a lost set: NaN margins, 100 % failure."""
        if margin is None:
            return cls(int(n_directions), float("nan"), float("nan"), 100.0, False)
        m = np.asarray(margin, float)
        return cls(int(m.size), float(np.mean(m)), float(np.min(m)), 100.0 * float(np.mean(m < 0)), bool(np.all(m >= 0)))

    def _science(self) -> dict[str, object]:
        """JSON-ready: ``mean_margin``, ``min_margin``, ``failure_percent``."""
        return {"mean_margin": self.mean_margin, "min_margin": self.min_margin, "failure_percent": self.failure_percent}


class GridMetrics:
    """``mean_margin``, ``min_margin`` and ``failure_percent`` of a result's ``stats`` (a :class:`MarginStats`).

    Mixed into the results that carry a margin vector (the RMS analysis, a
    failure case), so the grid metrics are derived in one place.
    """

    stats: MarginStats

    @property
    def mean_margin(self) -> float:
        """Mean of eq. 32 over the query directions (sampled)."""
        return self.stats.mean_margin

    @property
    def min_margin(self) -> float:
        """Minimum of eq. 32 over the query directions (sampled; see the searched worst direction)."""
        return self.stats.min_margin

    @property
    def failure_percent(self) -> float:
        """Percentage of query directions with m < 0 (sampled)."""
        return self.stats.failure_percent


def margin_stats_per_row(margin: np.ndarray) -> dict[str, np.ndarray]:
    """:class:`MarginStats` of every row of a (samples, directions) array, as arrays of shape (samples,).

    Keys: ``mean_margin``, ``min_margin``, ``failure_percent`` and
    ``controllable`` (1.0 where every margin of the row is >= 0, else 0.0).
    """
    m = np.asarray(margin, float)
    return {
        "mean_margin": np.mean(m, axis=1),
        "min_margin": np.min(m, axis=1),
        "failure_percent": 100.0 * np.mean(m < 0, axis=1),
        "controllable": np.all(m >= 0, axis=1).astype(float),
    }


@dataclass(frozen=True)
class HoverScale:
    """λ of the attainable set from hover along each direction, or how far hover lies outside it.

    Attributes
    ----------
    scale : ndarray, shape (n,) or None
        ``a_AMS``; None when hover is outside the set or no directions were given.
    ams : AttainableMomentSet or None
        The set with its origin at hover (None when hover is outside).
    hover_violation : float
        0 when hover is inside, else its distance beyond the most violated
        facet (channel units).
    error : OriginOutsideError or None
        The set's own message when hover is outside.
    from_centre : AttainableMomentSet or None
        When hover is outside: the same set seen from its centre (inside by
        construction), from which the violation was measured.
    """

    scale: np.ndarray | None
    ams: AttainableMomentSet | None
    hover_violation: float
    error: OriginOutsideError | None = None
    from_centre: AttainableMomentSet | None = None

    @property
    def hover_possible(self) -> bool:
        """True when hover is inside the set (within its tolerance)."""
        return self.ams is not None


def hover_scale(B: np.ndarray, u_min: np.ndarray, u_max: np.ndarray, origin: np.ndarray, directions: np.ndarray | None) -> HoverScale:
    """λ from ``origin`` (hover) along each direction of the set ``{B u : u_min <= u <= u_max}``.

    Parameters
    ----------
    B : ndarray, shape (k, m)
    u_min, u_max : ndarray, shape (m,)
    origin : ndarray, shape (k,)
        The hover point, absolute.
    directions : ndarray, shape (n, k), or None
        None builds the set only (``scale`` is then None).

    Returns
    -------
    HoverScale
        When hover is outside, ``hover_violation`` is
        ``max(normals @ (origin - centre) - offsets)`` of the set seen from its
        centre: hover's distance beyond the most violated facet.
    """
    try:
        ams = AttainableMomentSet(B, u_min, u_max, origin=origin)
    except OriginOutsideError as exc:
        # The same set seen from its centre (always inside, also when every u_min > 0).
        centre = np.asarray(B, float) @ ((np.asarray(u_min, float) + np.asarray(u_max, float)) / 2.0)
        box = AttainableMomentSet(B, u_min, u_max, origin=centre)
        violation = float(np.max(box.normals @ (np.asarray(origin, float) - centre) - box.offsets))
        return HoverScale(None, None, violation, exc, box)
    return HoverScale(None if directions is None else boundary_scale(ams, directions), ams, 0.0)
