"""The configuration study of Zhang et al. (2021): the sweep, the single- and multi-variable optima and their figures."""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .._result import Result
from .._validate import as_count
from ..errors import InputError
from ..runtime.executor import MapLike
from .parameters import mirror_symmetric, single_variable
from .point import DesignPoint, design_verdicts, finite_or_none
from .problem import DesignProblem
from .search import MULTI_MAXITER, SINGLE_MAXITER, SWEEP_STEP_DEG, optimize_multi, optimize_single, sweep, sweep_size

if TYPE_CHECKING:
    from matplotlib.figure import FigureBase

__all__ = ["DEFINITIONS", "STUDY_MODES", "DesignStudy", "ObjectiveDescription", "StageFactory", "describe_objective", "design_study", "infeasibility"]

#: What :func:`design_study`'s ``mode`` accepts.
STUDY_MODES: tuple[str, ...] = ("single", "multi", "both")


@dataclass(frozen=True, repr=False)
class DesignStudy(Result):
    """The configuration study of Zhang et al. (2021): sweep, single- and multi-variable optima.

    Attributes
    ----------
    problem : DesignProblem
    mode : str
        ``"single"``, ``"multi"`` or ``"both"``.
    seed : int
    designs : dict of str to ndarray, shape (n_rotors,)
        Tilts [rad] of ``initial`` and of each optimum found.
    points : dict of str to DesignPoint
        The figures of each design.
    sweep_deg, sweep_cost, sweep_condition : ndarray, shape (n,)
        The dense sweep of the single angle [deg], its cost and cond(S B).
    mirror_symmetric : ndarray, shape (n_rotors,) or None
        The mirror-symmetric stage that seeds the multi-variable search.
    mirror_names : tuple of str
        Its variables.
    seconds : dict of str to float
        Wall time of each stage (``one_cost_evaluation``: mean of 50).
    infeasible : dict of str to str
        The optimization stages (``single``, ``multi``) that found no design
        meeting the constraints, each with the reason; such a stage has no
        entry in ``designs`` and ``points``.
    searches : dict of str to dict
        Each differential evolution (``single``, ``mirror_symmetric``,
        ``multi``): its generations against the cap, evaluations, whether it
        converged (scipy's population-spread test) or stopped at its generation
        cap, scipy's message, and whether its start was kept over its result
        (:func:`optimize_single`'s ``diagnostics``).
    verdicts : dict of str to dict
        Each design's three verdicts with their numbers
        (:func:`~alloc.design.point.design_verdicts`).
    """

    _timing_fields = ("seconds",)
    _summary_fields = ("mode", "seed", "feasible")

    problem: DesignProblem
    mode: str
    seed: int
    designs: dict[str, np.ndarray]
    points: dict[str, DesignPoint]
    sweep_deg: np.ndarray
    sweep_cost: np.ndarray
    sweep_condition: np.ndarray
    mirror_symmetric: np.ndarray | None
    mirror_names: tuple[str, ...]
    seconds: dict[str, float]
    infeasible: dict[str, str] = field(default_factory=dict)
    searches: dict[str, dict[str, object]] = field(default_factory=dict)
    verdicts: dict[str, dict[str, object]] = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        """Whether every requested optimization stage found a design that meets the constraints."""
        return not self.infeasible

    def _science(self) -> dict[str, object]:
        """JSON-ready: the study's settings, the sweep, each design's figures and the definitions.

        A stage without a feasible design is null, with its reason under ``infeasible``;
        sweep angles where hover is lost have a null ``sweep_cost``.
        """
        problem, req = self.problem, self.problem.requirements
        data: dict[str, object] = {"plant": problem.plant.name, "channels": list(problem.channels),
                                   "rms_source": problem.rms_source, "rms": problem.design_set.to_dict(),
                                   "n_rms_directions": int(problem.directions.shape[0]),
                                   "objective": problem.objective, "cost_vertices": problem.cost_vertices,
                                   "failure_objective": problem.failure_objective, "failure_weight": problem.failure_weight,
                                   "direction_kind": req.directions, "condition_limit": problem.condition_limit,
                                   "condition_constrained": problem.condition_definition, "seed": self.seed,
                                   "requirements": req.to_dict(),
                                   "sweep_deg": self.sweep_deg,
                                   "sweep_cost": [finite_or_none(v) if self.problem.objective == "cost" else float(v) for v in self.sweep_cost],
                                   "sweep_condition": self.sweep_condition,
                                   "feasible": self.feasible, "infeasible": dict(self.infeasible)}
        if self.mirror_symmetric is not None:
            data["mirror_symmetric"] = problem.point(self.mirror_symmetric).to_dict() | {"variables": list(self.mirror_names)}
        for name in ("initial", "single", "multi"):
            if name in self.points:
                data[name] = self.points[name].to_dict()
                if name in self.verdicts:
                    data[name]["verdicts"] = self.verdicts[name]
            elif name in self.infeasible:
                data[name] = None
        data["searches"] = {name: dict(info) for name, info in self.searches.items()}
        data["definitions"] = DEFINITIONS | {"objective_value": str(describe_objective(problem))}
        return data

    def plot(self, *, figure: str = "sweep", title: str | None = None, fig: FigureBase | None = None) -> FigureBase:
        """One of the study's figures (:func:`alloc.plots.draw_design_study`): ``"sweep"`` (fig. 11), ``"sections"`` (figs. 12, 14, 15), ``"cdf"`` (fig. 13).

        Parameters
        ----------
        figure : {"sweep", "sections", "cdf"}
        title : str, optional
        fig : matplotlib.figure.Figure or SubFigure, optional
            Where to draw (a new Figure when None).

        Returns
        -------
        matplotlib.figure.FigureBase
            The figure drawn on (``fig``, or a new Figure on matplotlib's
            object API: the user's pyplot backend is not touched).
        """
        from ..plots import draw_design_study

        return draw_design_study(self, figure=figure, title=title, fig=fig)


#: What each figure of a design in ``optimize.json`` means.
DEFINITIONS: dict[str, str] = {
    "cost": "J = sum over the query vertices of 1/lambda, lambda = a_AMS/a_RMS (eq. 2-3); null when hover is not attainable",
    "cost_mean": "mean over the query vertices of 1/lambda",
    "cost_hull": "sum of 1/lambda over the n_hull_vertices vertices of the convex hull of the RMS vertex set "
                 "(the reading comparable with the paper's table 1)",
    "unique": "the metrics over the distinct query vertices (the eq. 20-24 grid repeats its poles)",
    "condition_number": "the constrained one (condition_constrained)",
    "condition_number_scaled": "cond(S B), B rows divided by the requirements' channel scales (units-free)",
    "condition_number_force_moment": "cond of the unscaled effectiveness: thrust T [N] and moments L, M, N [N m] per unit omega^2",
    "required_scale": "largest s with s*(D + M) inside the design's AMS (every disturbance point with every maneuver "
                      "corner, exact); disturbance_scale: the same for D alone",
    "verdicts": "grid_controllable: eq. 31 on the query vertices (sampled); directional_controllable: eq. 31 along every "
                "direction, certified interval [lower, upper] on min m (eq. 32); controllable: required_scale >= 1 (D + M "
                "inside the design's AMS, exact for the disturbance points); value null (undecided) with its reason",
    "oei_worst_cost": "worst J (on the objective's vertex set) over the one-rotor-inoperative cases; oei_mean_cost: their mean",
    "rms_source": "projection: the n_z, p_dot, r_dot coordinates of the vertices of the 4-D RMS (the paper's R^3 projection); "
                  "three_channel: an RMS built in the design's channels on its own grid",
}


@dataclass(frozen=True)
class ObjectiveDescription:
    """What the optimizer of a design problem minimises and under which constraint, in words (for every output).

    Attributes
    ----------
    objective : str
        The minimised quantity, e.g. ``"J = sum of 1/lambda over every query vertex"``.
    constraint : str
        The constraint, e.g. ``"cond(S B) <= 10"``.
    """

    objective: str
    constraint: str

    def __str__(self) -> str:
        """``"<objective>, under <constraint>"``: the sentence of ``optimize.json`` and the printed report."""
        return f"{self.objective}, under {self.constraint}"


def describe_objective(problem: DesignProblem) -> ObjectiveDescription:
    """What the optimizer of ``problem`` minimises, and under which condition-number limit.

    Parameters
    ----------
    problem : DesignProblem

    Returns
    -------
    ObjectiveDescription
        E.g. objective ``"J = sum of 1/lambda over the RMS hull's vertices + 1 x worst one-rotor-inoperative J"``,
        constraint ``"cond(S B) <= 10"``.
    """
    if problem.objective == "required_scale":
        text = "-required_scale (the exact required scale, maximised)"
    else:
        where = "the RMS hull's vertices" if problem.cost_vertices == "hull" else "every query vertex"
        text = f"J = sum of 1/lambda over {where}"
        if problem.failure_objective:
            text += f" + {problem.failure_weight:g} x {problem.failure_objective} one-rotor-inoperative J"
    return ObjectiveDescription(text, f"{_condition_name(problem)} <= {problem.condition_limit:g}")


def _condition_name(problem: DesignProblem) -> str:
    """The constrained condition number's name: ``cond(S B)`` or ``cond(B_force_moment)``."""
    return "cond(S B)" if problem.condition_definition == "scaled" else "cond(B_force_moment)"


def infeasibility(problem: DesignProblem, tilts: np.ndarray) -> str:
    """Why a design (the best one a search found) is not reported: each violated constraint, by name.

    Parameters
    ----------
    problem : DesignProblem
        Its condition-number limit and extra constraints.
    tilts : ndarray, shape (n_rotors,)
        Rotor tilts [rad].

    Returns
    -------
    str
        ``"no feasible design: ..."`` naming each violated constraint with its
        value, or that hover is not attainable when every constraint holds.
    """
    parts = []
    c = problem.condition_number(tilts)
    if c > problem.condition_limit * (1 + 1e-9):
        parts.append(f"{_condition_name(problem)} = {c:.4g} > limit {problem.condition_limit:g} at the best design found")
    for i, g in enumerate(problem.extra_constraints):
        v = g(tilts)
        if v > 1e-9:
            parts.append(f"extra constraint {i} = {v:.4g} > 0")
    if not parts:
        parts.append("hover is not attainable at the best design found")
    return "no feasible design: " + "; ".join(parts)


def design_study(
    problem: DesignProblem,
    *,
    mode: str = "both",
    seed: int = 0,
    map: MapLike | None = None,
    stages: StageFactory | None = None,
) -> DesignStudy:
    """Run the configuration study: sweep the single angle, then the single- and/or multi-variable optima.

    The multi-variable search is seeded by a mirror-symmetric stage, itself
    seeded by the initial design and the single-variable optimum, so it is
    never worse than either.

    Parameters
    ----------
    problem : DesignProblem
    mode : str
        ``"single"``, ``"multi"`` or ``"both"``.
    seed : int
        Seed of every differential-evolution run.
    map : callable, optional
        Map-like callable (``map(func, iterable)``) for the DE populations.
    stages : callable, optional
        ``stages(description, total, unit)`` opens the progress of one stage
        (a context manager whose ``update(n)`` counts n units done; e.g.
        :class:`alloc.runtime.progress.Stage`): the sweep counts designs,
        each differential evolution its generations, the figures their designs.

    Returns
    -------
    DesignStudy
        A stage whose best design violates a constraint or loses hover is
        left out of ``designs`` and named, with its reason, in ``infeasible``.
    """
    if mode not in STUDY_MODES:
        raise InputError(f"mode must be one of {', '.join(STUDY_MODES)}; got {mode!r}")
    as_count(seed, "seed", minimum=0)
    clock = time.perf_counter
    seconds: dict[str, float] = {}
    plant = problem.plant
    initial = plant.tilts_rad
    problem.objective_value(initial)  # loads any compiled kernel before the clock starts
    t0 = clock()
    for _ in range(50):
        problem.objective_value(initial)
    seconds["one_cost_evaluation"] = (clock() - t0) / 50
    designs = {"initial": initial}
    t0 = clock()
    single_param = single_variable(plant)
    with _open(stages, "tilt sweep", sweep_size(single_param, SWEEP_STEP_DEG), "design") as st:
        angles, costs, conds = sweep(problem, single_param, SWEEP_STEP_DEG, progress=st.update)
    seconds["sweep"] = clock() - t0
    symmetric, names = None, ()
    infeasible: dict[str, str] = {}
    searches: dict[str, dict[str, object]] = {}
    found: dict[str, np.ndarray] = {}

    def accept(name: str, tilts: np.ndarray) -> None:
        # A reported optimum meets the constraints and keeps hover; otherwise the stage says why it has none.
        found[name] = tilts
        if problem.feasible(tilts) and np.all(problem.attainable(tilts) > 0):
            designs[name] = tilts
        else:
            infeasible[name] = infeasibility(problem, tilts)

    if mode in ("single", "both"):
        t0 = clock()
        with _open(stages, "single-variable optimum (differential evolution)", SINGLE_MAXITER, "generation") as st:
            accept("single", optimize_single(problem, seed=seed, map=map, progress=st.update,
                                             diagnostics=searches.setdefault("single", {})))
        seconds["single"] = clock() - t0
    if mode in ("multi", "both"):
        t0 = clock()
        mirror = mirror_symmetric(plant)
        starts = [initial] + ([found["single"]] if "single" in found else [])
        with _open(stages, "mirror-symmetric optimum (differential evolution)", MULTI_MAXITER, "generation") as st:
            symmetric = optimize_multi(problem, seed=seed, param=mirror, start_tilts=starts, map=map, progress=st.update,
                                       diagnostics=searches.setdefault("mirror_symmetric", {}))
        names = tuple(mirror.names)
        seconds["mirror_symmetric"] = clock() - t0
        t0 = clock()
        with _open(stages, "multi-variable optimum (differential evolution)", MULTI_MAXITER, "generation") as st:
            accept("multi", optimize_multi(problem, seed=seed, start_tilts=[symmetric] + starts[1:], map=map, progress=st.update,
                                           diagnostics=searches.setdefault("multi", {})))
        seconds["multi"] = clock() - t0
    points, verdicts = {}, {}
    with _open(stages, "figures of each design", len(designs), "design") as st:
        for name, t in designs.items():
            points[name] = problem.point(t)
            verdicts[name] = design_verdicts(problem, t, points[name])
            st.update(1)
    return DesignStudy(problem, mode, int(seed), designs, points, angles, costs, conds, symmetric, names, seconds, infeasible,
                       searches, verdicts)


#: ``stages(description, total, unit)``: opens the progress of one stage (a context manager with ``update(n)``).
StageFactory = Callable[[str, int, str], AbstractContextManager]


class _NoStage:
    """The progress of a stage nobody watches."""

    def __enter__(self) -> _NoStage:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def update(self, n: int = 1) -> None:
        return None


def _open(stages: StageFactory | None, description: str, total: int, unit: str) -> AbstractContextManager:
    return _NoStage() if stages is None else stages(description, total, unit)

