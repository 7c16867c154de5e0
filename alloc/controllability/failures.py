"""Effector failures: failed, stuck and degraded rotors, their attainable sets and margins.

A failure changes the rotors' input limits only:

* ``"off"``: the rotor gives no thrust (``u = 0``), whatever its ω_min;
* ``"stuck"``: the rotor is stuck at ω = ``value`` [rad/s] (``u = value²``);
* ``"degraded"``: the rotor reaches only a fraction ``value`` of its ω_max²
  (``u_max = max(u_min, value * u_max)``).

The AMS follows (a fixed input is a zero-width generator plus a shift of the
centre), its origin stays at hover, and every λ follows.  When hover itself is
outside the failed AMS, the case says so (``hover_possible = False`` with the
distance) instead of computing margins from outside the set.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np

from .._result import Result
from .._ties import tolerant_order
from ..aircraft.channels import CHANNELS, hover_point
from ..aircraft.plant import Plant
from ..aircraft.rotors import effectiveness_matrix
from ..errors import AllocError, InputError
from ..geometry.ams import AttainableMomentSet
from ..runtime.executor import MapLike, run_map
from .containment import ContainmentResult, exact_containment
from .directional import DirectionalCertificate, certify_sets
from .margins import GridMetrics, HoverScale, MarginStats, hover_scale, margins
from .requirements import Requirements
from .rms import RMSResult, analyse
from .verdicts import finite_or_reason

if TYPE_CHECKING:
    from matplotlib.figure import FigureBase

__all__ = ["FAILURE_KINDS", "Failure", "FailureAnalysis", "FailureCase", "analyse_failures", "failed_ams", "failed_limits", "failure_combinations"]

FAILURE_KINDS: tuple[str, ...] = ("off", "stuck", "degraded")


@dataclass(frozen=True)
class Failure:
    """One failure case: which rotors, and how they fail.

    Attributes
    ----------
    rotors : tuple of int
        Indices of the failed rotors (0-based).
    kind : str
        ``"off"``, ``"stuck"`` or ``"degraded"``.
    value : float
        ``"stuck"``: ω [rad/s]; ``"degraded"``: the remaining fraction of ω_max²; unused for ``"off"``.
    """

    rotors: tuple[int, ...]
    kind: str = "off"
    value: float = 0.0

    def label(self, plant: Plant) -> str:
        """A readable name of the case, e.g. ``"P1 off"`` or ``"P2+P3 stuck at 300 rad/s"``.

        Parameters
        ----------
        plant : Plant
            Gives the rotor names of the indices.

        Returns
        -------
        str
        """
        names = "+".join(plant.rotors[i].name for i in self.rotors) or "none"
        if self.kind == "off":
            return f"{names} off"
        if self.kind == "stuck":
            return f"{names} stuck at {self.value:g} rad/s"
        return f"{names} at {100 * self.value:g} % of omega_max^2"


def _check(plant: Plant, failure: Failure) -> None:
    if failure.kind not in FAILURE_KINDS:
        raise InputError(f"failure kind must be one of {', '.join(FAILURE_KINDS)}; got {failure.kind!r}")
    bad = [i for i in failure.rotors if not 0 <= i < plant.n_rotors]
    if bad:
        raise InputError(f"failed rotor index {bad[0]} is out of range for a plant with {plant.n_rotors} rotors")
    if failure.kind == "stuck" and not plant.omega_min_rad_s <= failure.value <= plant.omega_max_rad_s:
        raise InputError(f"a stuck rotor's omega must be within [{plant.omega_min_rad_s}, {plant.omega_max_rad_s}] rad/s; got {failure.value}")
    if failure.kind == "degraded" and not 0.0 <= failure.value <= 1.0:
        raise InputError(f"a degraded rotor's remaining fraction must be within [0, 1]; got {failure.value}")


def failed_limits(plant: Plant, failure: Failure) -> tuple[np.ndarray, np.ndarray]:
    """Input limits ``(u_min, u_max)`` [rad²/s²] of all rotors under ``failure``.

    Parameters
    ----------
    plant : Plant
        Its rotor count and ω limits.
    failure : Failure
        Which rotors fail and how.

    Returns
    -------
    u_min, u_max : ndarray, shape (n_rotors,)
        The limits of ``u = ω²`` [rad²/s²]; only the failed rotors differ from the plant's.

    Raises
    ------
    InputError
        An unknown kind, a rotor index out of range, a stuck ω outside
        [ω_min, ω_max], or a degraded fraction outside [0, 1].
    """
    _check(plant, failure)
    u_min, u_max = plant.u_min.copy(), plant.u_max.copy()
    idx = list(failure.rotors)
    if failure.kind == "off":
        u_min[idx] = u_max[idx] = 0.0
    elif failure.kind == "stuck":
        u_min[idx] = u_max[idx] = failure.value**2
    else:
        u_max[idx] = np.maximum(u_min[idx], failure.value * u_max[idx])
    return u_min, u_max


def failed_ams(plant: Plant, failure: Failure, tilts: object = None, channels: Sequence[str] = CHANNELS) -> tuple[AttainableMomentSet | None, float]:
    """The AMS with its origin at hover under ``failure``, or ``(None, distance)`` when hover is lost.

    Parameters
    ----------
    plant : Plant
        The aircraft.
    failure : Failure
        Which rotors fail and how (see :func:`failed_limits`).
    tilts : array_like, shape (n_rotors,), optional
        Rotor tilts [rad] (default: the plant file's).
    channels : sequence of str
        Coordinates of the set, any subset of ``("n_z", "p_dot", "q_dot", "r_dot")``.

    Returns
    -------
    ams : AttainableMomentSet or None
    hover_violation : float
        0 when hover is attainable, else how far outside the set hover lies
        (along the violated facet's normal, in channel units).
    """
    hs = _failed_hover_scale(plant, failure, tilts, channels, None)
    return hs.ams, hs.hover_violation


def _failed_hover_scale(plant: Plant, failure: Failure, tilts: object, channels: Sequence[str], directions: np.ndarray | None) -> HoverScale:
    u_min, u_max = failed_limits(plant, failure)
    return hover_scale(effectiveness_matrix(plant, tilts, channels), u_min, u_max, hover_point(channels), directions)


def _failed_acai(hs: HoverScale, channels: Sequence[str]) -> float:
    """ACAI of hover in the failed set: from the set seen from hover, or (hover lost) from its centre."""
    from ..allocation.acai import acai

    if hs.hover_possible:
        return acai(hs.ams)
    return acai(hs.from_centre, point=hover_point(channels))


@dataclass(frozen=True, repr=False)
class FailureCase(GridMetrics, Result):
    """Margins of one failure case against the RMS, and its three verdicts.

    Attributes
    ----------
    failure : Failure
    label : str
    hover_possible : bool
    hover_violation : float
        Facet excess of hover outside the failed AMS: the largest
        ``n_j . hover - b_j`` over its facets (channel units; 0 when hover is
        possible).  Not the distance: :attr:`hover_distance` is.
    margin : ndarray, shape (n,) or None
        Equation 32 per RMS direction (None when hover is lost).
    exact : ContainmentResult or None
        Exact containment of the disturbance hull and of D ⊕ M in the failed
        AMS (None when hover is lost: nothing is attainable from hover).
    acai : float
        Available control authority index (Du et al.): the signed distance
        from hover to the failed AMS's boundary, positive inside, in the
        channels' own (unscaled) units (:func:`alloc.allocation.acai`).
    directional : DirectionalCertificate or None
        The certified interval on min m over every direction in the failed
        AMS (None when hover is lost, a trim failed, the certificate was
        skipped or does not apply: :attr:`directional_reason`).
    directional_reason : str or None
        Why :attr:`directional` is None while hover is possible.
    evidence_reason : str or None
        Why every verdict is undecided (the nominal RMS's failed trims), or None.
    """

    _summary_fields = ("label", "hover_possible", "min_margin", "controllable")

    failure: Failure
    label: str
    hover_possible: bool
    hover_violation: float
    margin: np.ndarray | None
    exact: ContainmentResult | None = None
    acai: float = float("nan")
    directional: DirectionalCertificate | None = None
    directional_reason: str | None = None
    evidence_reason: str | None = None

    @property
    def hover_distance(self) -> float:
        """Euclidean distance from hover to the failed AMS (channel units, unscaled): ``-acai`` when lost, else 0."""
        return 0.0 if self.hover_possible else -float(self.acai)

    @property
    def disturbance_scale(self) -> float:
        """Largest s with s·D inside the failed AMS (0 when hover is lost)."""
        return 0.0 if self.exact is None else self.exact.disturbance_scale

    @property
    def required_scale(self) -> float:
        """Largest s with s·(D ⊕ M) inside the failed AMS (0 when hover is lost)."""
        return 0.0 if self.exact is None else self.exact.required_scale

    @property
    def controllable(self) -> bool | None:
        """The containment verdict of this case: hover possible and ``required_scale >= 1``; None when a trim failed."""
        if self.evidence_reason is not None:
            return None
        if self.exact is None:
            return False
        return None if finite_or_reason({"required_scale": self.exact.required_scale}) else self.exact.controllable

    @property
    def directional_controllable(self) -> bool | None:
        """Eq. 31 over every direction in the failed AMS (certified); False when hover is lost; None when undecided."""
        if self.evidence_reason is not None:
            return None
        if not self.hover_possible:
            return False
        return None if self.directional is None else self.directional.verdict

    @property
    def grid_controllable(self) -> bool | None:
        """Eq. 31 on the RMS's query directions (sampled); False when hover is lost; None when a trim failed."""
        if self.evidence_reason is not None:
            return None
        return self.stats.grid_controllable if self.margin is not None else False

    @property
    def verdict_reason(self) -> str | None:
        """Why a verdict of this case is undecided, or None when all three are decided."""
        if self.evidence_reason is not None:
            return self.evidence_reason
        if self.hover_possible and self.directional is None:
            return self.directional_reason
        if self.directional is not None and self.directional.verdict is None:
            return f"the certified interval straddles 0 (status {self.directional.status})"
        return None

    @property
    def stats(self) -> MarginStats:
        """The grid metrics of this case (a lost hover: NaN margins, 100 % failure)."""
        return MarginStats.of(self.margin)

    def _science(self) -> dict[str, object]:
        """JSON-ready row: the case, whether hover is possible (and how far it is lost), the three verdicts, the metrics."""
        cert = self.directional
        return {
            "case": self.label,
            "rotors": list(self.failure.rotors),
            "kind": self.failure.kind,
            "hover_possible": self.hover_possible,
            "hover_violation": self.hover_violation,
            "mean_margin": self.mean_margin,
            "min_margin": self.min_margin,
            "failure_percent": self.failure_percent,
            "controllable": self.controllable,
            "disturbance_scale": self.disturbance_scale,
            "required_scale": self.required_scale,
            "disturbance_points_outside": None if self.exact is None else self.exact.disturbance_points_outside,
            "acai": self.acai,
            "hover_distance": self.hover_distance,
            "directional_controllable": self.directional_controllable,
            "directional_min_margin": None if cert is None else [float(cert.lower), float(cert.upper)],
            "grid_controllable": self.grid_controllable,
            "verdict_reason": self.verdict_reason,
        }


@dataclass(frozen=True, repr=False)
class FailureAnalysis(Result):
    """Every failure case of one plant against its RMS.

    Attributes
    ----------
    nominal : RMSResult
        The analysis with every rotor working.
    cases : list of FailureCase
        Worst first.
    order : int or None
        1 or 2 for the combinations of :func:`failure_combinations`; None for
        a caller's own list of failures.
    directional : bool
        Whether the directional verdicts were certified (the nominal row's too).
    """

    _summary_fields = ("order", "n_cases")

    nominal: RMSResult
    cases: list[FailureCase]
    order: int | None
    directional: bool = False

    @property
    def n_cases(self) -> int:
        """Number of failure cases (the nominal row not counted)."""
        return len(self.cases)

    def rows(self) -> list[dict[str, object]]:
        """The nominal row, then each case's row (values as computed: NaN where a lost hover leaves a margin undefined)."""
        nominal = self.nominal
        ex = nominal.exact
        first = {"case": "nominal", "rotors": [], "kind": "none", "hover_possible": True, "hover_violation": 0.0} | nominal.stats.to_dict()
        from ..allocation.acai import acai

        if not self.directional and not nominal.skip_directional:
            nominal = replace(nominal, skip_directional=True)  # "not computed", like the cases
        cert = nominal.directional
        reasons = [v.reason for v in nominal.verdicts() if v.reason]
        first |= {"controllable": nominal.controllable, "disturbance_scale": ex.disturbance_scale, "required_scale": ex.required_scale,
                  "disturbance_points_outside": ex.disturbance_points_outside, "acai": acai(nominal.ams),
                  "hover_distance": 0.0, "directional_controllable": nominal.directional_controllable,
                  "directional_min_margin": None if cert is None else [float(cert.lower), float(cert.upper)],
                  "grid_controllable": nominal.grid_controllable, "verdict_reason": reasons[0] if reasons else None}
        return [first] + [c._science() for c in self.cases]

    def _science(self) -> dict[str, object]:
        """JSON-ready (``failures.json``): plant, order, channels, directions, requirements and every row.

        Per row the three verdicts (:mod:`alloc.controllability.verdicts`):
        ``controllable`` (containment, ``required_scale >= 1``),
        ``directional_controllable`` (certified, with its interval
        ``directional_min_margin`` = [lower, upper] on min m) and
        ``grid_controllable`` (eq. 31 on the grid); null (undecided) with
        ``verdict_reason``.  ``hover_distance`` is the Euclidean distance of
        a lost hover from the set, ``hover_violation`` its facet excess.  The
        margins are the paper's grid metrics.
        """
        nominal = self.nominal
        return {"plant": nominal.plant_name, "order": self.order, "channels": list(nominal.channels),
                "n_directions": nominal.n_directions, "requirements": nominal.requirements.to_dict(), "cases": self.rows(),
                "failure_percent_measure": nominal.failure_measure}

    def csv_rows(self) -> list[list[object]]:
        """A header and one row per case (floats as ``repr``; an undecided verdict as ``None``, a missing interval empty)."""
        out: list[list[object]] = [["case", "hover_possible", "hover_violation", "controllable", "required_scale",
                                    "disturbance_scale", "acai", "mean_margin", "min_margin", "failure_percent",
                                    "hover_distance", "directional_controllable", "directional_lower", "directional_upper",
                                    "grid_controllable"]]
        for r in self.rows():
            interval = r["directional_min_margin"] or [None, None]
            out.append([r["case"], r["hover_possible"], repr(r["hover_violation"]), r["controllable"], repr(r["required_scale"]),
                        repr(r["disturbance_scale"]), repr(r["acai"]), repr(r["mean_margin"]), repr(r["min_margin"]),
                        repr(r["failure_percent"]), repr(r["hover_distance"]), r["directional_controllable"],
                        "" if interval[0] is None else repr(interval[0]), "" if interval[1] is None else repr(interval[1]),
                        r["grid_controllable"]])
        return out

    def plot(self, *, title: str | None = None, fig: FigureBase | None = None) -> FigureBase:
        """Every failure case against the nominal plant (:func:`alloc.plots.draw_failure_cases`).

        Parameters
        ----------
        title : str, optional
        fig : matplotlib.figure.Figure or SubFigure, optional
            Where to draw (a new Figure when None).

        Returns
        -------
        matplotlib.figure.FigureBase
            The figure drawn on (``fig``, or a new Figure on matplotlib's
            object API: the user's pyplot backend is not touched).
        """
        from ..plots import draw_failure_cases

        return draw_failure_cases(self, title=title, fig=fig)


def failure_combinations(plant: Plant, order: int = 1, kind: str = "off", value: float = 0.0) -> list[Failure]:
    """Every single (order 1) or every single and double (order 2) failure of the plant's rotors.

    Parameters
    ----------
    plant : Plant
        Its rotor count.
    order : int
        1 or 2.
    kind : str
        ``"off"``, ``"stuck"`` or ``"degraded"``, the same for every case.
    value : float
        The :attr:`Failure.value` of every case (stuck ω [rad/s] or remaining
        fraction of ω_max²).

    Returns
    -------
    list of Failure
        Rotor i alone for each i, then (order 2) each pair ``(i, j)``, i < j.
    """
    if order not in (1, 2):
        raise InputError(f"order must be 1 or 2; got {order!r}")
    out = [Failure((i,), kind, value) for i in range(plant.n_rotors)]
    if order == 2:
        out += [Failure(pair, kind, value) for pair in combinations(range(plant.n_rotors), 2)]
    return out


def _case(task: tuple) -> FailureCase:
    """One failure case (a module-level function, so executors can ship it to workers).

    ``task``: plant, failure, tilts, channels, directions, a_required, the
    disturbance points, the maneuver half-widths, the disturbance hull (None:
    no certificate) and the evidence reason (failed trims, or None).
    """
    plant, failure, tilts, channels, directions, a_required, points, maneuver, hull, evidence = task
    hs = _failed_hover_scale(plant, failure, tilts, channels, directions)
    index = _failed_acai(hs, channels)
    label = failure.label(plant)
    if not hs.hover_possible:
        return FailureCase(failure, label, False, hs.hover_violation, None, None, index, evidence_reason=evidence)
    exact = exact_containment(hs.ams, points, maneuver)
    cert, why = None, evidence or "not computed: the certificate was not asked for (directional=False, or --no-directional)"
    if hull is not None and evidence is None:
        try:
            cert, why = certify_sets(hs.ams, hull, maneuver), None
        except AllocError as exc:
            why = f"the certificate does not apply to these sets: {exc}"
    return FailureCase(failure, label, True, 0.0, margins(hs.scale, a_required), exact, index, cert, why, evidence)


def _worst_first(case: FailureCase) -> tuple:
    """Hover lost first (largest violation first), then by the exact required scale, then by the grid min(m)."""
    if not case.hover_possible:
        return (0, -case.hover_violation, 0.0, 0.0)
    return (1, case.required_scale, case.min_margin, case.mean_margin)


def _sorted_worst_first(cases: list[FailureCase]) -> list[FailureCase]:
    """The cases by :func:`_worst_first`, values tied within 1e-12 relative (mirror rotors) in case order."""
    if not cases:
        return []
    keys = np.array([_worst_first(c) for c in cases], dtype=float).T
    return [cases[i] for i in tolerant_order(*keys)]


def analyse_failures(
    plant: Plant,
    req: Requirements | None = None,
    *,
    failures: Sequence[Failure] | None = None,
    order: int = 1,
    tilts: object = None,
    rms: RMSResult | None = None,
    map: MapLike | None = None,
    progress: Callable[[int], None] | None = None,
    directional: bool = False,
) -> FailureAnalysis:
    """Margins of every failure case against the RMS, worst case first.

    Parameters
    ----------
    plant : Plant
    req : Requirements, optional
        Default: the paper's, all four channels.
    failures : sequence of Failure, optional
        Default: every single (order 1) or single and double (order 2) rotor
        that is off.
    tilts : array_like, optional
        Rotor tilts [rad] (default: the plant file's).
    rms : RMSResult, optional
        A nominal analysis to reuse (its directions and required accelerations).
    map : callable, optional
        Map-like callable (``map(func, items)``, e.g. an executor's ``map``) for
        the cases; default serial in this process, with ``progress``.
    progress : callable, optional
        Called with the number of cases done.
    directional : bool, optional
        Certify the directional verdict of every case (about 1-4 s each in
        4-D, 1 s in 3-D; ``alloc failures`` does unless ``--no-directional``).
        Default False: that verdict is undecided, "not computed", and the
        nominal row's certificate is computed only if ``rms``'s is asked for.

    Returns
    -------
    FailureAnalysis
        The nominal analysis and the cases: hover-lost first (largest
        violation first), then by min(m).
    """
    nominal = analyse(plant, req, tilts=tilts) if rms is None else rms
    cases = failure_combinations(plant, order) if failures is None else list(failures)
    t = None if tilts is None else np.asarray(tilts, float)
    maneuver = np.array([nominal.requirements.maneuver[c] for c in nominal.channels])
    hull = nominal.disturbance.hull if directional else None
    tasks = [(plant, f, t, nominal.channels, nominal.directions, nominal.a_required, nominal.disturbance.points, maneuver, hull,
              nominal.evidence_reason) for f in cases]
    results = run_map(_case, tasks, map, progress)
    return FailureAnalysis(nominal, _sorted_worst_first(list(results)), order if failures is None else None, directional)
