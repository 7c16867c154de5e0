"""The tilt design problem of one plant against one RMS (Zhang et al. 2021, sections 3, 5): B(p), its figures, its cost.

The RMS is computed once (tilting changes the AMS, not the RMS); by default
its vertices are the paper's R³ projection of the 4-D RMS
(:mod:`alloc.design.requirement_set`).  For tilts p the effectiveness B(p)
comes from :class:`~alloc.aircraft.rotors.TiltEffectiveness`, the AMS's ray
scales along the RMS directions from a :class:`~alloc.geometry.ray_batch.RayBatch`
seen from hover, and the cost J (equation 3) from :mod:`alloc.design.cost`.
The constraint is a condition number of the effectiveness matrix, by default
with its rows divided by the channel scales of the requirements (so it does
not depend on units), ``cond(S B(p)) <= c̄``; or of the unscaled thrust/moment
matrix (``condition_definition="force_moment"``).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._helpers import readonly
from .._validate import as_vector
from ..aircraft.channels import hover_point
from ..aircraft.plant import Plant
from ..aircraft.rotors import tilt_effectiveness
from ..controllability.containment import exact_containment
from ..controllability.margins import MarginStats, hover_scale, margins
from ..controllability.requirements import Requirements
from ..controllability.rms import RMSResult
from ..errors import InputError
from ..geometry.ray_batch import RayBatch, box_ray_scales
from .cost import INFEASIBLE_COST, failure_costs, nominal_cost, objective_cost
from .point import DesignPoint
from .requirement_set import CONDITION_DEFINITIONS, COST_VERTICES, design_rms

__all__ = ["DEFAULT_CONDITION_LIMIT", "EFFECTIVENESS_CACHE", "OBJECTIVES", "DesignProblem"]

#: Default limit of cond(S B): the scaled effectiveness may be at most ten times
#: more effective in its strongest direction than in its weakest; evtol8's
#: preliminary design (φ = 5°) has 4.4 and the constraint binds near φ = 20°.
DEFAULT_CONDITION_LIMIT = 10.0
#: B(p) matrices a :class:`DesignProblem` keeps (the most recently built): more than one generation of a search.
EFFECTIVENESS_CACHE = 512
#: What :class:`DesignProblem`'s ``objective`` accepts: J (eq. 3, with the failure term if chosen) or the exact
#: max-min measure, the largest scale of the RMS (D ⊕ M) inside the AMS.
OBJECTIVES: tuple[str, ...] = ("cost", "required_scale")


def _float_vector(tilts: object) -> np.ndarray | None:
    """``tilts`` as a contiguous float64 array, or None for text (whose message :func:`~alloc._validate.as_vector` gives)."""
    try:
        return np.ascontiguousarray(tilts, dtype=float)
    except (TypeError, ValueError):
        return None


def _condition(A: np.ndarray) -> float:
    """The 2-norm condition number σ_max/σ_min of a finite A (k, m), k <= m: ``np.linalg.cond``'s value, without its wrapping."""
    sv = np.linalg.svd(A, compute_uv=False)
    return float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf


def _support_points(points: np.ndarray) -> np.ndarray:
    """The points whose support function is that of ``points`` (shape (p, k)): their hull's vertices, or all distinct
    points when they do not span R^k (a flat disturbance set, e.g. a plant without aerodynamics)."""
    from scipy.spatial import ConvexHull, QhullError

    if points.shape[0] > points.shape[1]:
        try:
            return points[ConvexHull(points).vertices]
        except QhullError:
            pass
    return np.unique(points, axis=0)


@dataclass
class DesignProblem:
    """The tilt optimization problem of one plant against one RMS.

    Parameters
    ----------
    plant : Plant
    requirements : Requirements, optional
        The RMS requirements (see :func:`~alloc.design.requirement_set.design_rms`):
        default the paper's 4-channel RMS (12 x 12 x 24 = 3,456 vertices),
        projected onto the design's channels.
    condition_limit : float
        c̄ of ``cond <= c̄``.
    extra_constraints : sequence of callables, optional
        Functions of the tilts [rad] that must be <= 0 at a feasible design.
    failure_objective : {None, "worst", "mean"}
        None: the objective is the nominal J.  ``"worst"`` or ``"mean"``: add
        ``failure_weight`` times the worst or mean J over the one-rotor-off cases.
    failure_weight : float
        Weight of the one-rotor-off term, non-negative (default 1).
    objective : {"cost", "required_scale"}
        ``"cost"``: minimise :meth:`cost` (the paper's J); ``"required_scale"``:
        maximise the exact required scale of :meth:`scales`.
    rms_source : {"projection", "three_channel"}
        The paper's projection of the 4-D RMS (default) or a new RMS in the design's channels.
    channels : sequence of str, optional
        The design's channels (default n_z, ṗ, ṙ: the paper's equation 13).
    cost_vertices : {"query", "hull"}
        J sums 1/λ over every query vertex (eq. 3, default) or over the vertices of the RMS's convex hull.
    condition_definition : {"scaled", "force_moment"}
        The constrained condition number: cond(S B) with S = diag(1 / channel
        scale) (default, units-free) or cond of the thrust/moment effectiveness
        (T in N; L, M, N in N m), the paper's probable reading.

    Attributes
    ----------
    design_set : DesignRMS
        The RMS vertices the design is scored on (:func:`~alloc.design.requirement_set.design_rms`).
    rms : RMSResult
        The RMS analysis they come from.
    directions : ndarray, shape (n, k)
        The unit query directions of the RMS vertices.
    a_required : ndarray, shape (n,)
        Their distances from hover [channel units].
    hover : ndarray, shape (k,)
        The hover point in the design's channels (the rays' origin).
    cost_rays : RayBatch
        The directions J sums over (every query vertex, or the hull's) with
        their ``a_RMS`` as weights, seen from hover.
    failure_cases : list
        The one-rotor-inoperative cases (empty unless ``failure_objective`` is set).
    failure_limits : tuple of (ndarray, ndarray)
        ``(u_min, u_max)`` [rad²/s²] of each case of :meth:`failure_costs`
        (every one-rotor-off case of the plant), read-only.
    """

    plant: Plant
    requirements: Requirements | None = None
    condition_limit: float = DEFAULT_CONDITION_LIMIT
    extra_constraints: Sequence[Callable[[np.ndarray], float]] = ()
    failure_objective: str | None = None
    failure_weight: float = 1.0
    objective: str = "cost"
    rms_source: str = "projection"
    channels: Sequence[str] | None = None
    cost_vertices: str = "query"
    condition_definition: str = "scaled"
    rms: RMSResult = field(init=False)

    def __post_init__(self) -> None:
        if not self.condition_limit > 1:
            raise InputError(f"condition_limit must exceed 1; got {self.condition_limit}")
        if self.failure_objective not in (None, "worst", "mean"):
            raise InputError(f"failure_objective must be None, 'worst' or 'mean'; got {self.failure_objective!r}")
        if not self.failure_weight >= 0:
            raise InputError(f"failure_weight must be non-negative; got {self.failure_weight}")
        if self.objective not in OBJECTIVES:
            raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}; got {self.objective!r}")
        if self.objective == "required_scale" and self.failure_objective:
            raise InputError("objective 'required_scale' takes no failure_objective (it is the nominal exact max-min measure)")
        if self.cost_vertices not in COST_VERTICES:
            raise InputError(f"cost_vertices must be one of {', '.join(COST_VERTICES)}; got {self.cost_vertices!r}")
        if self.condition_definition not in CONDITION_DEFINITIONS:
            raise InputError(f"condition_definition must be one of {', '.join(CONDITION_DEFINITIONS)}; got {self.condition_definition!r}")
        self.design_set = design_rms(self.plant, self.requirements, channels=self.channels, source=self.rms_source)
        ds = self.design_set
        self.requirements = ds.rms.requirements
        self.rms = ds.rms
        self.channels = ds.channels
        self.directions = ds.directions
        self.a_required = ds.a_required
        pick = ds.hull_index if self.cost_vertices == "hull" else slice(None)
        self.hover = np.array(hover_point(self.channels), dtype=float)
        self.hover.flags.writeable = False
        self.cost_rays = RayBatch(self.hover, self.directions[pick], self.a_required[pick])
        self._query_rays = RayBatch(self.hover, self.directions)
        self._row_scale = 1.0 / ds.scales
        self._hull_points = _support_points(ds.disturbance_points)
        self._maneuver = ds.maneuver
        from ..controllability.failures import failed_limits, failure_combinations

        self.failure_cases = failure_combinations(self.plant, 1) if self.failure_objective else []
        self.failure_limits = tuple((readonly(lo), readonly(hi))
                                    for lo, hi in (failed_limits(self.plant, f) for f in failure_combinations(self.plant, 1)))
        self._limits = (readonly(self.plant.u_min), readonly(self.plant.u_max))
        self._effectiveness_cache: OrderedDict[bytes, np.ndarray] = OrderedDict()
        self._effectiveness_of = tilt_effectiveness(self.plant, self.channels)
        self._force_moment_of = tilt_effectiveness(self.plant, self.channels, unscaled=True)

    # -------------------------------------------------------------- figures
    def effectiveness(self, tilts: np.ndarray) -> np.ndarray:
        """B(p) in the problem's channels (the last ``EFFECTIVENESS_CACHE`` are kept, so the cost and the constraint build it once).

        A differential evolution evaluates the constraint for a whole
        generation before the cost, so the cache holds more than one
        generation's candidates.

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].

        Returns
        -------
        ndarray, shape (k, n_rotors)
            Channel values per unit ``u = ω²``: :func:`~alloc.aircraft.rotors.effectiveness_matrix`
            to rounding, from :func:`~alloc.aircraft.rotors.tilt_effectiveness`.

        Raises
        ------
        InputError
            If ``tilts`` are not n_rotors finite numbers (:func:`alloc._validate.as_vector`).
        """
        vector = _float_vector(tilts)
        cache = self._effectiveness_cache
        # only a vector of the right length can be a key: every key was checked (finite) when B was built
        B = cache.get(vector.tobytes()) if vector is not None and vector.shape == (self.plant.n_rotors,) else None
        if B is None:
            vector = self._valid_tilts(tilts, vector)
            key = vector.tobytes()
            B = self._effectiveness_of(vector)
            B.flags.writeable = False
            cache[key] = B
            if len(cache) > EFFECTIVENESS_CACHE:
                cache.popitem(last=False)
        return B

    def _valid_tilts(self, tilts: object, vector: np.ndarray | None) -> np.ndarray:
        """``vector`` (``tilts`` as a float array, None for text) when it holds one finite angle per rotor; else
        :func:`~alloc._validate.as_vector`'s error, which names what is wrong (checked here first: as_vector costs
        more than a design's B)."""
        if vector is None or vector.shape != (self.plant.n_rotors,) or not np.isfinite(vector).all():
            vector = as_vector(tilts, "tilts", self.plant.n_rotors)
        return vector

    def condition_number(self, tilts: np.ndarray, definition: str | None = None) -> float:
        """A condition number of the design: the constrained one (``condition_definition``) unless ``definition`` names another.

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].
        definition : {None, "scaled", "force_moment"}
            ``"scaled"``: cond(S B), B with its rows divided by the channel
            scales; ``"force_moment"``: cond of the thrust [N] / moment [N m]
            effectiveness (:func:`~alloc.aircraft.rotors.force_moment_matrix`).

        Returns
        -------
        float
            The 2-norm condition number [-].
        """
        definition = self.condition_definition if definition is None else definition
        if definition == "force_moment":
            return _condition(self._force_moment_of(self._valid_tilts(tilts, _float_vector(tilts))))
        if definition != "scaled":
            raise InputError(f"definition must be one of {', '.join(CONDITION_DEFINITIONS)}; got {definition!r}")
        return _condition(self._row_scale[:, None] * self.effectiveness(tilts))

    def condition_numbers(self, tilts: np.ndarray) -> dict[str, float]:
        """Both condition numbers of :meth:`condition_number` at ``tilts`` [rad], shape (n_rotors,), by definition name."""
        return {name: self.condition_number(tilts, name) for name in CONDITION_DEFINITIONS}

    def attainable(
        self, tilts: np.ndarray, directions: np.ndarray | None = None, limits: tuple[np.ndarray, np.ndarray] | None = None
    ) -> np.ndarray:
        """a_AMS from hover along every RMS direction (or the given ones); zeros if hover is not attainable.

        ``limits`` = (u_min, u_max) replaces the plant's input limits (a failure case).

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].
        directions : ndarray, shape (n, k), optional
            Query directions in the problem's channels (default: the RMS
            directions); need not be unit length.
        limits : tuple of ndarray, shape (n_rotors,), optional
            ``(u_min, u_max)`` [rad²/s²]; default the plant's.

        Returns
        -------
        ndarray, shape (n,)
            λ with ``hover + λ d`` on the AMS boundary; all zero when B is rank
            deficient or hover is outside the AMS, and 0 where λ is not finite.
        """
        u_min, u_max = self._limits if limits is None else limits
        B = self.effectiveness(tilts)
        if directions is None:
            return self._query_rays.scales(B, u_min, u_max)
        return box_ray_scales(B, u_min, u_max, self.hover, directions)

    def margin_factors(self, tilts: np.ndarray) -> np.ndarray:
        """Equation 2: λ_i = a_AMS(d_i) / a_RMS(d_i).

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].

        Returns
        -------
        ndarray, shape (n,)
            One factor per RMS direction [-] (0 where :meth:`attainable` gives 0).
        """
        return self.attainable(tilts) / self.a_required

    def nominal_cost(self, tilts: np.ndarray, limits: tuple[np.ndarray, np.ndarray] | None = None) -> float:
        """Equation 3 on the objective's vertex set: J = Σ 1/λ_i (``INFEASIBLE_COST`` if hover is not attainable).

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].
        limits : tuple of ndarray, shape (n_rotors,), optional
            ``(u_min, u_max)`` [rad²/s²] in place of the plant's (a failure case).

        Returns
        -------
        float
            J [-] over every query vertex (``cost_vertices="query"``) or the RMS
            hull's vertices (``"hull"``): :func:`alloc.design.cost.nominal_cost`.
        """
        u_min, u_max = self._limits if limits is None else limits
        return nominal_cost(self.cost_rays, self.effectiveness(tilts), u_min, u_max)

    def failure_costs(self, tilts: np.ndarray) -> np.ndarray:
        """J of every one-rotor-inoperative case of :attr:`failure_limits`, on the objective's vertex set.

        The failed sets come from the nominal facets (the subsets without the
        failed rotor, offsets updated: :meth:`alloc.geometry.ray_batch.RayBatch.changed_inverse_sums`)
        instead of a new set per case; equal to :meth:`nominal_cost` with the
        failed limits to rounding (tested).

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].

        Returns
        -------
        ndarray, shape (len(failure_limits),)
            J with rotor i off, for each case (``INFEASIBLE_COST`` where hover is lost or the set is flat).
        """
        return failure_costs(self.cost_rays, self.effectiveness(tilts), *self._limits, self.failure_limits)

    def cost(self, tilts: np.ndarray) -> float:
        """The objective: J, plus ``failure_weight`` times the worst or mean one-rotor-inoperative J if selected.

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].

        Returns
        -------
        float
            The objective [-] (the nominal J when ``failure_objective`` is None).
        """
        j = self.nominal_cost(tilts)
        if not self.failure_objective:
            return j
        return objective_cost(j, self.failure_costs(tilts), self.failure_objective, self.failure_weight)

    def point(self, tilts: np.ndarray) -> DesignPoint:
        """The design's figures: J in its three forms, both condition numbers, margins, one-rotor-off J, exact scales.

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].

        Returns
        -------
        DesignPoint
            Its ``angles_deg`` are ``tilts`` in degrees.
        """
        ds = self.design_set
        a = self.attainable(tilts)
        lost = bool(np.any(a <= 0))
        inverse = np.full(a.shape, np.inf) if lost else self.a_required / a
        m = margins(a, self.a_required)
        stats = MarginStats.of(m)
        unique = MarginStats.of(m[ds.unique_index])
        jf = self.failure_costs(tilts)
        jf = np.where(jf >= INFEASIBLE_COST, np.inf, jf)  # the figures are the true J: +inf where hover is lost, not the optimizer's penalty
        d_scale, r_scale = self.scales(tilts)
        conds = self.condition_numbers(tilts)
        return DesignPoint(
            angles_deg=[float(v) for v in np.degrees(tilts)],
            cost=math.inf if lost else float(np.sum(inverse)),
            condition_number=conds[self.condition_definition],
            failure_percent=stats.failure_percent,
            min_margin=stats.min_margin,
            mean_margin=stats.mean_margin,
            oei_worst_cost=float(np.max(jf)),
            oei_mean_cost=float(np.mean(jf)),
            disturbance_scale=d_scale,
            required_scale=r_scale,
            cost_mean=math.inf if lost else float(np.mean(inverse)),
            cost_hull=math.inf if lost else float(np.sum(inverse[ds.hull_index])),
            n_vertices=int(a.size),
            n_hull_vertices=int(ds.hull_index.size),
            condition_number_scaled=conds["scaled"],
            condition_number_force_moment=conds["force_moment"],
            objective_value=self.objective_value(tilts),
            feasible=self.feasible(tilts),
            unique={
                "n_vertices": int(ds.unique_index.size),
                "cost": math.inf if lost else float(np.sum(inverse[ds.unique_index])),
                "mean_margin": unique.mean_margin,
                "min_margin": unique.min_margin,
                "failure_percent": unique.failure_percent,
            },
        )

    def scales(self, tilts: np.ndarray) -> tuple[float, float]:
        """Exact containment scales of the design ``tilts`` [rad], shape (n_rotors,): ``(disturbance_scale, required_scale)``.

        Both are 0 when hover is lost or the AMS is flat.  ``required_scale`` is the largest s with s·(D ⊕ M) inside the design's
        AMS (every disturbance with every maneuver), by support functions
        over the facets (:func:`alloc.controllability.containment.exact_containment`).

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].

        Returns
        -------
        tuple of float
            ``(disturbance_scale, required_scale)`` [-].
        """
        hs = hover_scale(self.effectiveness(tilts), self.plant.u_min, self.plant.u_max, self.hover, None)
        if not hs.hover_possible or hs.ams.is_flat:
            return 0.0, 0.0
        ex = exact_containment(hs.ams, self._hull_points, self._maneuver)
        return ex.disturbance_scale, ex.required_scale

    def objective_value(self, tilts: np.ndarray) -> float:
        """What the optimizer minimises at ``tilts`` [rad]: :meth:`cost` (``objective="cost"``) or ``-required_scale``."""
        if self.objective == "required_scale":
            return -self.scales(tilts)[1]
        return self.cost(tilts)

    def feasible(self, tilts: np.ndarray, *, slack: float = 1e-9) -> bool:
        """Whether the tilts satisfy the condition-number limit and every extra constraint.

        Parameters
        ----------
        tilts : ndarray, shape (n_rotors,)
            Rotor tilts [rad].
        slack : float
            Tolerance: ``cond(S B) <= condition_limit * (1 + slack)`` and
            ``g(tilts) <= slack`` for each of ``extra_constraints``.

        Returns
        -------
        bool
        """
        return self.condition_number(tilts) <= self.condition_limit * (1 + slack) and all(g(tilts) <= slack for g in self.extra_constraints)


