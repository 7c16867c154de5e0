"""A design's figures of merit (the paper's table 1 columns and what makes them comparable), and the one missing-value rule of J."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._helpers import finite_or_none as _finite
from .._result import Result
from .cost import INFEASIBLE_COST

__all__ = ["HOVER_LOST_REASON", "DesignPoint", "design_verdicts", "finite_or_none", "verdicts_text"]

#: Why a design's J is null in a report.
HOVER_LOST_REASON = "hover is not attainable (or the AMS is flat): no finite margin factor"


def finite_or_none(value: float) -> float | None:
    """A figure for JSON: None where the design has no finite value (hover lost: ``INFEASIBLE_COST``, or inf/NaN).

    Parameters
    ----------
    value : float
        A cost-like figure [-].

    Returns
    -------
    float or None
    """
    return None if value >= INFEASIBLE_COST else _finite(value)


@dataclass(frozen=True, repr=False)
class DesignPoint(Result):
    """A design and its figures of merit: the paper's table 1 columns and what makes them comparable.

    Attributes
    ----------
    angles_deg : list of float
        Tilt of each rotor [deg], length n_rotors.
    cost : float
        J = Σ 1/λ_i over every query vertex (equation 3) [-]; ``inf`` if hover is not attainable (some λ_i = 0;
        the optimizer's finite penalty :data:`~alloc.design.cost.INFEASIBLE_COST` appears only in ``objective_value``).
    condition_number : float
        The constrained condition number (the problem's ``condition_definition``) [-].
    failure_percent : float
        Percentage of query vertices with a margin below zero [%].
    min_margin, mean_margin : float
        Smallest and mean margin ``m = (a_AMS - a_RMS) / a_AMS`` (equation 32,
        :func:`~alloc.controllability.margins.margins`) over the query vertices [-].
    oei_worst_cost, oei_mean_cost : float
        Worst and mean J (on the objective's vertex set) over the one-rotor-inoperative cases [-]; ``inf`` where a
        case loses hover; NaN if not computed.
    disturbance_scale, required_scale : float
        Exact containment scales of D and of D ⊕ M in the design's AMS (0 when
        hover is lost); the design is controllable when ``required_scale >= 1``.
    cost_mean : float
        Mean 1/λ over the query vertices [-].
    cost_hull : float
        Σ 1/λ over the vertices of the RMS's convex hull [-] (the reading comparable with the paper's J).
    n_vertices, n_hull_vertices : int
        Query vertices and hull vertices.
    condition_number_scaled, condition_number_force_moment : float
        cond(S B) with the rows divided by the channel scales, and cond of the
        unscaled thrust/moment effectiveness (T in N; L, M, N in N m) [-].
    objective_value : float
        What the optimizer minimises at this design (J on the objective's
        vertex set, plus the failure term if chosen; or ``-required_scale``).
    feasible : bool
        Whether the design meets the condition-number limit and every extra constraint.
    unique : dict
        ``n_vertices``, ``cost``, ``mean_margin``, ``min_margin``, ``failure_percent``
        over the distinct query vertices (the grid repeats its poles).
    """

    _summary_fields = ("angles_deg", "cost", "required_scale", "feasible")

    angles_deg: list[float]
    cost: float
    condition_number: float
    failure_percent: float
    min_margin: float
    mean_margin: float
    oei_worst_cost: float = float("nan")
    oei_mean_cost: float = float("nan")
    disturbance_scale: float = float("nan")
    required_scale: float = float("nan")
    cost_mean: float = float("nan")
    cost_hull: float = float("nan")
    n_vertices: int = 0
    n_hull_vertices: int = 0
    condition_number_scaled: float = float("nan")
    condition_number_force_moment: float = float("nan")
    objective_value: float = float("nan")
    feasible: bool = True
    unique: dict[str, float] = field(default_factory=dict)

    def _science(self) -> dict[str, object]:
        """JSON-ready: every attribute under its own name; a J without a finite value is null with ``cost_reason``."""
        data: dict[str, object] = {
            "angles_deg": self.angles_deg,
            "cost": finite_or_none(self.cost),
            "cost_mean": finite_or_none(self.cost_mean),
            "cost_hull": finite_or_none(self.cost_hull),
            "n_vertices": self.n_vertices,
            "n_hull_vertices": self.n_hull_vertices,
            "objective_value": finite_or_none(self.objective_value),
            "feasible": self.feasible,
            "condition_number": self.condition_number,
            "condition_number_scaled": self.condition_number_scaled,
            "condition_number_force_moment": self.condition_number_force_moment,
            "failure_percent": self.failure_percent,
            "min_margin": self.min_margin,
            "mean_margin": self.mean_margin,
            "oei_worst_cost": finite_or_none(self.oei_worst_cost),
            "oei_mean_cost": finite_or_none(self.oei_mean_cost),
            "disturbance_scale": self.disturbance_scale,
            "required_scale": self.required_scale,
            "controllable": bool(self.required_scale >= 1.0),
            "unique": {k: (finite_or_none(v) if k == "cost" else v) for k, v in self.unique.items()},
        }
        if data["cost"] is None:
            data["cost_reason"] = HOVER_LOST_REASON
        if data["oei_worst_cost"] is None and not np.isnan(self.oei_worst_cost):
            data["oei_reason"] = "a one-rotor-inoperative case loses hover: no finite margin factor"
        return data


def design_verdicts(problem: object, tilts: np.ndarray, point: DesignPoint) -> dict[str, object]:
    """The three verdicts of one design (:mod:`alloc.controllability.verdicts`), each with its numbers.

    Parameters
    ----------
    problem : DesignProblem
        The design problem (its RMS, maneuver limits, effectiveness and hover point).
    tilts : ndarray, shape (n_rotors,)
        The design's rotor tilts [rad].
    point : DesignPoint
        Its figures (:meth:`DesignProblem.point`): the grid margins and the containment scales.

    Returns
    -------
    dict
        ``grid_controllable`` (eq. 31 on the query vertices, sampled, with
        ``min_margin``), ``directional_controllable`` (eq. 31 over every
        direction, certified, with ``lower``/``upper``/``gap``) and
        ``controllable`` (D ⊕ M inside the design's AMS, with
        ``required_scale``): each ``{"value": true/false/null, "word", ...,
        "reason"}``.  Hover lost: every verdict is no.
    """
    from ..controllability.directional import certify_sets
    from ..controllability.margins import hover_scale
    from ..controllability.verdicts import verdict_word
    from ..errors import AllocError
    from ..geometry.hull import PointHull

    def entry(value: bool | None, reason: str | None, numbers: dict[str, float | None]) -> dict[str, object]:
        return {"value": value, "word": verdict_word(value), **numbers, "reason": reason}

    req = problem.requirements  # type: ignore[attr-defined]
    maneuver = np.array([req.maneuver[c] for c in problem.channels])  # type: ignore[attr-defined]
    hs = hover_scale(problem.effectiveness(tilts), problem.plant.u_min, problem.plant.u_max, problem.hover, None)  # type: ignore[attr-defined]
    lost = not hs.hover_possible or hs.ams.is_flat
    grid = entry(False if lost else bool(point.min_margin >= 0), None, {"min_margin": finite_or_none(point.min_margin)})
    scale = point.required_scale
    contain = entry(None if not math.isfinite(scale) else bool(scale >= 1.0),
                    None if math.isfinite(scale) else "the required scale is not a finite number",
                    {"required_scale": finite_or_none(scale)})
    empty: dict[str, float | None] = {"lower": None, "upper": None, "gap": None}
    if lost:
        return {"grid_controllable": grid, "directional_controllable": entry(False, None, empty),
                "controllable": contain}
    points = problem.design_set.disturbance_points  # type: ignore[attr-defined]
    try:
        cert = certify_sets(hs.ams, PointHull(points, np.zeros(points.shape[1])), maneuver)
    except AllocError as exc:
        directional = entry(None, f"the certificate does not apply to these sets: {exc}", empty)
    else:
        directional = entry(cert.verdict, None if cert.verdict is not None else
                            f"the certified interval straddles 0 (status {cert.status})",
                            {"lower": float(cert.lower), "upper": float(cert.upper), "gap": float(cert.gap)})
    return {"grid_controllable": grid, "directional_controllable": directional, "controllable": contain}


def verdicts_text(verdicts: dict[str, object]) -> str:
    """One line of a design's three verdicts with their numbers (the optimize figures and console).

    Parameters
    ----------
    verdicts : dict
        :func:`design_verdicts` of the design.
    """
    g, d, c = (verdicts[k] for k in ("grid_controllable", "directional_controllable", "controllable"))
    dnum = "" if d["lower"] is None else f" [{d['lower']:.4f}, {d['upper']:.4f}]"  # type: ignore[index]
    if d["value"] is None and d["reason"]:  # type: ignore[index]
        dnum += f" ({str(d['reason']).split(':')[0]})"  # type: ignore[index]
    gnum = "" if g["min_margin"] is None else f" (min m {g['min_margin']:.3f})"  # type: ignore[index]
    cnum = "" if c["required_scale"] is None else f" (scale {c['required_scale']:.3f})"  # type: ignore[index]
    return (f"controllable {c['word']}{cnum}, directional {d['word']}{dnum}, "  # type: ignore[index]
            f"grid {g['word']}{gnum}")  # type: ignore[index]
