"""The three controllability verdicts, each named for what it proves, and the evidence each needs.

=============================== ===============================================================
``grid_controllable``           the paper's eq. 31 on its query grid: every sampled direction has
                                ``a_AMS >= a_RMS``.  Sampled: a thin failing band between grid
                                directions is not seen.
``directional_controllable``    eq. 31 over **every** direction: min over the unit sphere of the
                                margin of eq. 32 is >= 0, proved by an interval [lower, upper] on
                                that minimum (:mod:`alloc.controllability.directional`).
``controllable``                the disturbance hull D plus the maneuver box M (Minkowski sum
                                D ⊕ M: every disturbance with every maneuver at once) inside the
                                AMS, ``required_scale >= 1``.  Exact for the disturbance points it
                                was given (:mod:`alloc.controllability.containment`).
=============================== ===============================================================

``controllable`` implies ``directional_controllable`` (a point ``a_D(d) d + a_M(d) d`` of eq. 30
lies in D ⊕ M), which implies ``grid_controllable`` for every grid; none of the converse
implications holds (``tests/controllability/test_verdicts.py`` has a case for each).

A verdict is ``None`` (undecided, JSON ``null`` with a ``reason``) when part of its evidence is
missing: a trim that did not converge (its disturbance points are not in D), a number that is not
finite, a certificate whose interval straddles 0.  It is never ``True`` then.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .._helpers import finite_or_none
from .._result import Result

__all__ = ["PROVES", "VERDICT_NAMES", "Verdict", "finite_or_reason", "trim_evidence_reason", "verdict_word"]

#: The three verdicts, from the weakest (sampled) to the strongest (the full physical requirement).
VERDICT_NAMES: tuple[str, ...] = ("grid_controllable", "directional_controllable", "controllable")

#: What each verdict proves, one line each (the JSON ``proves`` field and the docs' table).
PROVES: dict[str, str] = {
    "grid_controllable": "eq. 31 on the query grid: a_AMS >= a_D + a_M along every sampled direction (sampled)",
    "directional_controllable": ("eq. 31 along every direction: min over the unit sphere of m = (a_AMS - a_D - a_M) / a_AMS "
                                 ">= 0 (certified interval [lower, upper] on that minimum)"),
    "controllable": ("D + M (Minkowski sum: every disturbance with every maneuver at once) inside the AMS, required_scale >= 1 "
                     "(exact for the disturbance points given)"),
}


def verdict_word(value: bool | None) -> str:
    """``"yes"``, ``"no"`` or ``"undecided"`` for a verdict ``value`` of True, False or None."""
    return "undecided" if value is None else ("yes" if value else "no")


@dataclass(frozen=True, repr=False)
class Verdict(Result):
    """One verdict with its numbers and, when undecided, why.

    Attributes
    ----------
    name : str
        One of :data:`VERDICT_NAMES`.
    value : bool or None
        True (yes), False (no) or None (undecided).
    numbers : dict of str to float or None
        The numbers the verdict rests on (channel units; None where undefined).
    reason : str or None
        Why the verdict is undecided (None when it is decided).
    """

    _summary_fields = ("name", "value", "reason")

    name: str
    value: bool | None
    numbers: dict[str, float | int | None] = field(default_factory=dict)
    reason: str | None = None

    def __post_init__(self) -> None:
        if self.name not in VERDICT_NAMES:
            raise ValueError(f"name must be one of {', '.join(VERDICT_NAMES)}; got {self.name!r}")
        if self.value is None and not self.reason:
            raise ValueError(f"an undecided verdict needs its reason; {self.name} has none")

    @property
    def word(self) -> str:
        """``"yes"``, ``"no"`` or ``"undecided"``."""
        return verdict_word(self.value)

    def _science(self) -> dict[str, object]:
        """JSON-ready: ``value`` (true, false or null), ``word``, ``reason``, the numbers and what the verdict proves."""
        return {"value": self.value, "word": self.word, "reason": self.reason,
                **{k: _plain(v) for k, v in self.numbers.items()}, "proves": PROVES[self.name]}


def _plain(v: float | int | None) -> float | int | None:
    if v is None or isinstance(v, int):
        return v
    return finite_or_none(v)


def trim_evidence_reason(n_trims: int, n_failed: int) -> str | None:
    """The reason a verdict resting on the disturbance set is undecided, or None when every trim converged.

    Parameters
    ----------
    n_trims : int
        Envelope points whose trim entered the disturbance set's computation.
    n_failed : int
        Of those, the ones whose trim did not converge (their points are missing from D).
    """
    if n_failed <= 0:
        return None
    return (f"{n_failed:,} of {n_trims:,} trims failed: their disturbance points are missing from D, "
            "so a yes would rest on part of the envelope only")


def finite_or_reason(numbers: dict[str, float]) -> str | None:
    """The reason a verdict is undecided when one of its ``numbers`` (name to value) is not finite (overflow, NaN), or None."""
    bad = [k for k, v in numbers.items() if not math.isfinite(v)]
    if not bad:
        return None
    return f"{bad[0]} is {numbers[bad[0]]!r}: not a finite number, so the verdict is not proved"
